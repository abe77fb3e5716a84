"""Does the spinal rhythm survive? CPG frequency and amplitude per terrain, for one or two hierarchies.

    python -m hiercpg.experiments.rhythm [--task a1_joint] [--checkpoint FILE] [--trials 5] [--vx 0.9]
        [--compare <second policy> [--compare_task a1_descending_climb]] [--device D] [--json] [--out DIR]

Phase 3 (a1_joint) lets the spinal policy change; this puts a policy on the six terrains of the delay
experiment (hiercpg.experiments.delays.TERRAINS) and reports, per terrain, the mean CPG frequency nu / 2 pi
[Hz] and amplitude r of the robots while they walk (until each reaches the end or falls), their spread
over robots, and the success share. With --compare the second policy runs the same terrains (e.g. the
frozen climbing pair against the jointly fine-tuned one). Writes rhythm.csv, rhythm_trace.csv (robot 0's
front-right foot per step: spinal target, offsets, executed, in the hip frame) and rhythm.png (that foot's
executed height until robot 0 reaches the end or falls, one panel per terrain, the policies overlaid).
"""

from __future__ import annotations

import math
from pathlib import Path

import torch

from hiercpg.cli import one_line_errors, positive_int, print_row
from hiercpg.experiments.common import (
    FootTrace,
    PolicySource,
    add_compare_args,
    course_env_cfg,
    descending_policy,
    experiment_parser,
    parse_experiment_args,
    policy_sources,
    save_figure,
    source_env,
    walk_course,
    write_csv,
    write_run_record,
)
from hiercpg.experiments.delays import TERRAINS, course


def run_terrain(terrain: str, source: PolicySource, vx: float, trials: int, device: str) -> tuple[dict, list[dict]]:
    """The rhythm of `trials` robots of one policy on one terrain, and robot 0's front-right foot trace."""
    cfg = course_env_cfg(course(terrain), source.env_cfg)
    course_end = cfg.terrain.course_end
    duration = course_end / vx * 1.5 + 3.0
    env = source_env(source, cfg, trials, vx, duration, device)
    policy = descending_policy(env, source, device)
    frequency_sum = torch.zeros(trials, device=device)
    amplitude_sum = torch.zeros(trials, device=device)
    walking_steps = torch.zeros(trials, device=device)
    trace = FootTrace(env, 0, ("FR",))

    def record(step: int, reached: torch.Tensor, fell: torch.Tensor) -> None:
        if not bool(reached[0] | fell[0]):  # robot 0 still on its way (a fallen robot is reset)
            trace.record((step + 1) * env.dt)
        walking = (~reached & ~fell).float()
        frequency_sum.add_(env.cpg.nu.mean(dim=1) / (2.0 * math.pi) * walking)
        amplitude_sum.add_(env.cpg.r.mean(dim=1) * walking)
        walking_steps.add_(walking)

    walk = walk_course(env, policy, duration, course_end, record)
    steps = walking_steps.clamp(min=1.0)
    frequency, amplitude = frequency_sum / steps, amplitude_sum / steps
    summary = {
        "terrain": terrain,
        "frequency_hz": round(frequency.mean().item(), 3),
        "frequency_spread_hz": round(frequency.std().item(), 3) if trials > 1 else 0.0,
        "amplitude": round(amplitude.mean().item(), 3),
        "success": round(walk.success().float().mean().item(), 3),
        "trials": trials,
    }
    return summary, trace.rows


def plot(trace_rows: list[dict], labels: dict[str, str], terrains: list[str], path: Path) -> None:
    """Robot 0's executed FR foot height per terrain, one line per policy (labels: source -> legend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(terrains), 1, figsize=(8, 1.6 * len(terrains) + 0.6), sharex=True, squeeze=False)
    for ax, terrain in zip(axes[:, 0], terrains, strict=True):
        for name, label in labels.items():
            rows = [r for r in trace_rows if r["source"] == name and r["terrain"] == terrain]
            ax.plot([r["t"] for r in rows], [r["FR_z_exec"] for r in rows], lw=1, label=label)
        ax.set_ylabel(f"{terrain}\nFR z [m]", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncol=2)
    axes[-1, 0].set_xlabel("time [s] (robot 0, executed foot height in the hip frame)")
    fig.tight_layout()
    save_figure(fig, path)


def main(argv: list[str] | None = None) -> list[dict]:
    parser = experiment_parser("python -m hiercpg.experiments.rhythm", __doc__)
    parser.add_argument("--terrains", nargs="+", default=list(TERRAINS), choices=list(TERRAINS), help="terrains")
    parser.add_argument("--trials", type=positive_int, default=5, help="robots per terrain")
    parser.add_argument("--vx", type=float, default=0.9, help="commanded speed [m/s]")
    add_compare_args(parser, "run through the same terrains")
    args = parse_experiment_args(parser, argv, "rhythm")
    sources = policy_sources(args)

    rows, trace_rows = [], []
    with one_line_errors():
        for terrain in args.terrains:
            for name, source in sources.items():
                torch.manual_seed(args.seed)  # every policy and terrain from the same draws, whatever ran before
                summary, trace = run_terrain(terrain, source, args.vx, args.trials, args.device)
                row = {"source": name, "task": source.task.name, **summary}
                rows.append(row)
                trace_rows += [{"source": name, "terrain": terrain, **r} for r in trace]
                print_row(
                    row,
                    args.json,
                    f"{name:8s} {terrain:14s} CPG {row['frequency_hz']:.2f} Hz (+-{row['frequency_spread_hz']:.2f}), "
                    f"r {row['amplitude']:.2f}, success share {row['success']:.1f} ({args.trials} robots)",
                )
    write_run_record(args)
    write_csv(args.out / "rhythm.csv", rows)
    if trace_rows:  # empty only if every robot 0 fell on its first step
        write_csv(args.out / "rhythm_trace.csv", trace_rows)
    labels = {name: f"{name}: {source.task.name}" for name, source in sources.items()}
    plot(trace_rows, labels, args.terrains, args.out / "rhythm.png")
    return rows


if __name__ == "__main__":
    main()
