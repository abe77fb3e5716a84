"""Rough course (Fig. 4): one course of stairs, a high obstacle, gaps and uneven ground, N trials per speed.

    python -m hiercpg.experiments.rough_course [--checkpoint <descending model or actor>]
        [--spinal_checkpoint FILE] [--course resources/courses/paper_course.json]
        [--vx 0.5 0.9 1.5 2.0] [--trials 10] [--device D] [--json] [--out docs/experiments]

Each trial starts from a different position on the flat start; success = the trunk passes the end of the
course without a fall (hiercpg.envs.config.TerminationCfg); beside it, the successes under trunk contact and
tilt alone. The course is data: a JSON list of segments in walking order (see
hiercpg.terrain.courses.SEGMENT_FIELDS). Writes rough_course.csv, rough_course_trials.csv (per trial: what
ended it, where, when, and its start-to-end speed), rough_course_trace.csv (front-right and rear-left foot
x, z: spinal output, descending output, executed, for trial 0 at the speed nearest 0.9 m/s) and
rough_course.png with the segments shaded.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import torch

from hiercpg import RESOURCES_DIR
from hiercpg.cli import one_line_errors, positive_int, print_row
from hiercpg.envs.config import FALL_CAUSES
from hiercpg.envs.descending_env import DescendingEnvCfg
from hiercpg.experiments.common import (
    CourseWalk,
    FootTrace,
    PolicySource,
    course_env_cfg,
    descending_policy,
    experiment_parser,
    parse_experiment_args,
    save_figure,
    source_env,
    walk_course,
    write_csv,
    write_run_record,
)
from hiercpg.terrain.courses import load_course

DEFAULT_COURSE = RESOURCES_DIR / "courses" / "paper_course.json"
SEGMENT_COLORS = {
    "stairs_up": "gold",
    "stairs_down": "tomato",
    "box": "royalblue",
    "gap": "mediumpurple",
    "uneven": "seagreen",
}


CONTACT_AND_TILT = ("trunk_contact", "tilted")
"""The causes that end a course trial: the height test is reported, not acted on, so that one run gives the
success under the full fall rule and, beside it, under trunk contact and tilt alone."""


def run_speed(
    cfg: DescendingEnvCfg,
    source: PolicySource,
    vx: float,
    trials: int,
    device: str,
    spans: list[tuple[str, float, float]],
    trace_legs: tuple[str, ...] = (),
) -> tuple[dict, list[dict], list[dict]]:
    """Trials at one speed on the course of cfg (the source's env on a course); returns the row, one record per
    trial and (if trace_legs) trial 0's foot trace.

    A trial succeeds when the trunk passes the course's end with no fall cause firing on the way (the full
    rule); `successes_contact_tilt` counts those that passed with neither trunk contact nor tilt beyond the
    limit, whatever the height test said. The row also says how far the trunk got (mean over trials), in
    which segment (index:type) most failed trials ended, and how fast the successes walked (start to end)."""
    course_end = cfg.terrain.course_end
    duration = (course_end - cfg.terrain.courses.column_length) / vx * 1.5 + 4.0
    cfg = dataclasses.replace(cfg, terminations=dataclasses.replace(cfg.terminations, ends_episode=CONTACT_AND_TILT))
    env = source_env(source, cfg, trials, vx, duration, device)
    policy = descending_policy(env, source, device)
    trace = FootTrace(env, 0, trace_legs) if trace_legs else None

    def record(step: int, reached: torch.Tensor, fell: torch.Tensor) -> None:
        if trace is not None and not (fell[0] or reached[0]):
            trace.record((step + 1) * env.dt)

    walk = walk_course(env, policy, duration, course_end, record)
    records = trial_records(walk, vx, spans)
    ended = [r["ended_in"] for r in records if not r["success"]]
    row = {
        "vx": vx,
        "trials": trials,
        "successes": sum(r["success"] for r in records),
        "successes_contact_tilt": sum(r["success_contact_tilt"] for r in records),
        "falls": int(walk.first_causes.any(dim=1).sum()),
        "mean_furthest_x": round(float(walk.furthest_x.mean()), 2),
        "mean_speed_successes": mean_speed([r for r in records if r["success"]]),
        "most_failed_in": max(set(ended), key=ended.count) if ended else "",
    }
    return row, records, trace.rows if trace is not None else []


def trial_records(walk: CourseWalk, vx: float, spans: list[tuple[str, float, float]]) -> list[dict]:
    """One record per trial: success under the full rule and under contact and tilt alone, what ended it (the
    first fall causes, '' if none fired), where (x, segment index:type) and when, and its start-to-end speed."""
    records = []
    success, success_contact_tilt = walk.success().tolist(), walk.success(CONTACT_AND_TILT).tolist()
    for trial in range(walk.reached.shape[0]):
        causes = [c for c, on in zip(FALL_CAUSES, walk.first_causes[trial].tolist(), strict=True) if on]
        x = float(walk.first_x[trial]) if causes else float(walk.furthest_x[trial])
        records.append(
            {
                "vx": vx,
                "trial": trial,
                "success": success[trial],
                "success_contact_tilt": success_contact_tilt[trial],
                "ended_by": "+".join(causes),
                "ended_x": round(x, 3),
                "ended_in": segment_at(spans, x),
                "ended_t": round(float(walk.first_t[trial]), 2) if causes else None,
                "furthest_x": round(float(walk.furthest_x[trial]), 3),
                "speed": round(float(walk.speed[trial]), 3) if walk.reached[trial] else None,
            }
        )
    return records


def mean_speed(records: list[dict]) -> float | None:
    """Mean of the records' start-to-end speeds [m/s] (None if there are none)."""
    speeds = [r["speed"] for r in records if r["speed"] is not None]
    return round(sum(speeds) / len(speeds), 3) if speeds else None


def segment_at(spans: list[tuple[str, float, float]], x: float) -> str:
    """'index:type' of the course segment that holds x ('start' before the first, 'end' after the last)."""
    for index, (kind, start, end) in enumerate(spans):
        if start <= x < end:
            return f"{index}:{kind}"
    return "start" if spans and x < spans[0][1] else "end"


def plot(
    trace: list[dict], spans: list[tuple[str, float, float]], legs: tuple[str, ...], vx: float, path: Path
) -> None:
    """Foot x and z of the traced legs over time, terrain segments shaded by where the trunk was."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.array([r["t"] for r in trace])
    base_x = np.array([r["base_x"] for r in trace])
    fig, axes = plt.subplots(2 * len(legs), 1, figsize=(9, 2.0 * 2 * len(legs) + 0.6), sharex=True)
    shaded: list[str] = []
    for k, (leg, axis) in enumerate((leg, axis) for leg in legs for axis in ("z", "x")):
        ax = axes[k]
        for kind, start, end in spans:
            inside = (base_x >= start) & (base_x < end)
            if kind in SEGMENT_COLORS and inside.any():
                ax.axvspan(t[inside][0], t[inside][-1], color=SEGMENT_COLORS[kind], alpha=0.2, lw=0)
                shaded += [kind] if kind not in shaded else []
        spinal = np.array([r[f"{leg}_{axis}_spinal"] for r in trace])
        desc = np.array([r[f"{leg}_{axis}_desc"] for r in trace])
        ax.plot(t, spinal, color="darkorange", lw=1, label="spinal")
        ax.plot(t, desc, color="tab:blue", lw=1, label="descending")
        ax.plot(t, [r[f"{leg}_{axis}_exec"] for r in trace], "g:", lw=1.2, label="executed")
        ax.set_ylabel(f"{leg} {axis} [m]", fontsize=8)
        ax.grid(alpha=0.3)
    from matplotlib.patches import Patch

    handles, _ = axes[0].get_legend_handles_labels()
    keys = [Patch(color=SEGMENT_COLORS[k], alpha=0.2, label=k.replace("_", " ")) for k in shaded]
    # Above the panels, so that no trace is hidden; the shading key lists only the segments reached.
    fig.legend(handles=handles + keys, fontsize=7, ncol=3 + len(keys), loc="upper center", bbox_to_anchor=(0.5, 0.96))
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(
        f"rough course at {vx} m/s: foot targets of {', '.join(legs)} (shading: where the trunk was)", fontsize=9
    )
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    save_figure(fig, path)


def main(argv: list[str] | None = None) -> list[dict]:
    """Print one line (or JSON object) per speed; write CSVs and the figure under --out."""
    parser = experiment_parser("python -m hiercpg.experiments.rough_course", __doc__)
    parser.add_argument("--course", type=Path, default=DEFAULT_COURSE, help="course file (JSON list of segments)")
    parser.add_argument("--vx", type=float, nargs="+", default=[0.5, 0.9, 1.5, 2.0], help="commanded speeds [m/s]")
    parser.add_argument("--trials", type=positive_int, default=10, help="robots per speed, each from its own start")
    args = parse_experiment_args(parser, argv, "rough_course", check=lambda a: load_course(a.course))

    with one_line_errors():
        columns, spans = load_course(args.course)
        cfg = course_env_cfg(columns, args.policy.env_cfg)
        traced_vx = min(args.vx, key=lambda v: abs(v - 0.9))
        rows, records, trace = [], [], []
        for vx in args.vx:
            legs = ("FR", "RL") if vx == traced_vx else ()
            row, speed_records, rows_trace = run_speed(cfg, args.policy, vx, args.trials, args.device, spans, legs)
            trace = rows_trace or trace
            rows.append(row)
            records += speed_records
            print_row(
                row,
                args.json,
                f"vx={vx:.2f} m/s  successes={row['successes']}/{row['trials']} "
                f"(contact and tilt only: {row['successes_contact_tilt']})  falls={row['falls']}  "
                f"furthest x={row['mean_furthest_x']} m  most failed in: {row['most_failed_in'] or '-'}  "
                f"successes' speed={row['mean_speed_successes'] or '-'} m/s",
            )
    write_run_record(args)
    write_csv(args.out / "rough_course.csv", rows)
    write_csv(args.out / "rough_course_trials.csv", records)
    if trace:
        write_csv(args.out / "rough_course_trace.csv", trace)
        plot(trace, spans, ("FR", "RL"), traced_vx, args.out / "rough_course.png")
    return rows


if __name__ == "__main__":
    main()
