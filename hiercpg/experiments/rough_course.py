"""Rough course (Fig. 4): one course of stairs, a high obstacle, gaps and uneven ground, N trials per speed.

    python -m hiercpg.experiments.rough_course [--checkpoint <descending model or actor>]
        [--spinal_checkpoint FILE] [--course resources/courses/paper_course.json]
        [--vx 0.5 0.9 1.5 2.0] [--trials 10] [--device D] [--json] [--out docs/experiments]

Each trial starts from a different position on the flat start; success = the trunk passes the end of the
course without a fall. The course is data: a JSON list of segments in walking order (see
hiercpg.terrain.courses.SEGMENT_FIELDS). Writes rough_course.csv, rough_course_trace.csv (front-right and
rear-left foot x, z: spinal output, descending output, executed, for trial 0 at the speed nearest
0.9 m/s) and rough_course.png with the segments shaded.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from hiercpg import RESOURCES_DIR
from hiercpg.cli import UsageError, fail, positive_int, print_row, read_json
from hiercpg.envs.descending_env import DescendingEnvCfg
from hiercpg.experiments.common import (
    FootTrace,
    PolicySource,
    course_env_cfg,
    descending_policy,
    experiment_parser,
    outcome,
    parse_experiment_args,
    save_figure,
    source_env,
    walk_course,
    write_csv,
)
from hiercpg.rl.checkpoints import CheckpointError
from hiercpg.terrain.courses import CourseCfg, course_from_segments

DEFAULT_COURSE = RESOURCES_DIR / "courses" / "paper_course.json"
SEGMENT_COLORS = {
    "stairs_up": "gold",
    "stairs_down": "tomato",
    "box": "royalblue",
    "gap": "mediumpurple",
    "uneven": "seagreen",
}


def load_course(path: Path, seed: int = 0) -> tuple[np.ndarray, list[tuple[str, float, float]]]:
    """Columns and segment spans of a course file, with one-line errors for bad files."""
    segments = read_json(path, "course file")
    if not isinstance(segments, list) or not segments:
        raise UsageError(f"course file '{path}' must hold a non-empty JSON list of segments")
    return course_from_segments(segments, CourseCfg().column_length, np.random.default_rng(seed))


def run_speed(
    cfg: DescendingEnvCfg,
    source: PolicySource,
    vx: float,
    trials: int,
    device: str,
    spans: list[tuple[str, float, float]],
    trace_legs: tuple[str, ...] = (),
) -> tuple[dict, list[dict]]:
    """Trials at one speed on the course of cfg (the source's env on a course); returns the row and (if
    trace_legs) trial 0's foot trace.

    The row also says how far the trunk got (mean over trials) and in which segment most failed trials
    stopped (the one holding their furthest x)."""
    course_end = cfg.terrain.course_end
    duration = (course_end - cfg.terrain.courses.column_length) / vx * 1.5 + 4.0
    env = source_env(source, cfg, trials, vx, duration, device)
    policy = descending_policy(env, source, device)
    trace = FootTrace(env, 0, trace_legs) if trace_legs else None
    furthest = env.state.base_pos_w[:, 0].clone()

    def record(step: int, reached: torch.Tensor, fell: torch.Tensor) -> None:
        # A robot that fell was reset to the start in the same step: keep its furthest x from before.
        furthest.copy_(torch.where(fell | reached, furthest, torch.maximum(furthest, env.state.base_pos_w[:, 0])))
        if trace is not None and not (fell[0] or reached[0]):
            trace.record((step + 1) * env.dt)

    reached, fell = walk_course(env, policy, duration, course_end, record)
    success = outcome(reached, fell)
    stopped = [segment_at(spans, x) for x in furthest[~success].tolist()]
    row = {
        "vx": vx,
        "trials": trials,
        "successes": int(success.sum()),
        "falls": int(fell.sum()),
        "mean_furthest_x": round(float(furthest.mean()), 2),
        "most_failed_in": max(set(stopped), key=stopped.count) if stopped else "",
    }
    return row, trace.rows if trace is not None else []


def segment_at(spans: list[tuple[str, float, float]], x: float) -> str:
    """The kind of the course segment that holds x ('start' before the first, 'end' after the last)."""
    for kind, start, end in spans:
        if start <= x < end:
            return kind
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
    args = parse_experiment_args(parser, argv, "rough_course")
    from hiercpg.sim import resolve_device

    try:
        device = resolve_device(args.device)
        columns, spans = load_course(args.course)
        cfg = course_env_cfg(columns, args.policy.env_cfg)
        traced_vx = min(args.vx, key=lambda v: abs(v - 0.9))
        rows, trace = [], []
        for vx in args.vx:
            legs = ("FR", "RL") if vx == traced_vx else ()
            row, rows_trace = run_speed(cfg, args.policy, vx, args.trials, device, spans, legs)
            trace = rows_trace or trace
            rows.append(row)
            print_row(
                row,
                args.json,
                f"vx={vx:.2f} m/s  successes={row['successes']}/{row['trials']}  falls={row['falls']}  "
                f"furthest x={row['mean_furthest_x']} m  most failed in: {row['most_failed_in'] or '-'}",
            )
    except (UsageError, CheckpointError, ValueError) as error:
        fail(str(error))
    write_csv(args.out / "rough_course.csv", rows)
    if trace:
        write_csv(args.out / "rough_course_trace.csv", trace)
        plot(trace, spans, ("FR", "RL"), traced_vx, args.out / "rough_course.png")
    return rows


if __name__ == "__main__":
    main()
