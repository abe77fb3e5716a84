"""Sensorimotor delays (Fig. 5): success rates at 0.9 m/s on six terrains for delays of one sensor group
at a time (IMU, joint states, height map, all) in one policy's inputs at a time (spinal or descending).

    python -m hiercpg.experiments.delays [--checkpoint <descending policy>] [--spinal_checkpoint FILE]
        [--delays_ms 10 30 50 90 170 250 330] [--trials 5] [--vx 0.9] [--device D] [--json] [--out DIR]
        [--conditions descending:imu ...] [--compare <second descending policy> [--compare_task TASK]]

Every (policy, group, delay, trial) is one env of one batch per terrain, with its own ring buffer (the
policies were trained without delay). The height map only reaches the descending policy. Writes
delays.csv and delays.png (one heat map per policy and terrain; the delay also as a share of the gait
cycle, measured from the CPG frequencies of the undelayed robots).
"""

from __future__ import annotations

import itertools
import math
import textwrap
from pathlib import Path

import numpy as np
import torch

from hiercpg.cli import fail, one_line_errors, positive_int, print_row
from hiercpg.envs.delays import delay_columns
from hiercpg.experiments.common import (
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
from hiercpg.terrain.courses import CourseCfg, course_from_segments

START = [{"type": "flat", "length": 2.0}]
END = [{"type": "flat", "length": 2.0}]
TERRAINS = {
    "flat": [{"type": "flat", "length": 4.0}],
    "uneven": [{"type": "uneven", "amplitude": 0.08, "length": 4.0}],
    "upstairs": [{"type": "stairs_up", "step_height": 0.18, "step_width": 0.31, "steps": 5}],
    "downstairs": [
        {"type": "flat", "length": 0.0},
        {"type": "stairs_down", "step_height": 0.18, "step_width": 0.31, "steps": 5},
    ],
    "high_obstacle": [{"type": "box", "height": 0.30, "length": 1.0}],
    "gaps": [{"type": "gap", "width": 0.25}, {"type": "flat", "length": 1.24}, {"type": "gap", "width": 0.25}],
}
"""Each terrain is START + segments + END (downstairs starts on a 0.9 m platform: see course())."""
CONDITIONS = (
    ("spinal", "imu"),
    ("spinal", "joints"),
    ("spinal", "all"),
    ("descending", "imu"),
    ("descending", "joints"),
    ("descending", "vision"),
    ("descending", "all"),
)
"""(delayed policy, sensor group) pairs of the grid; `--conditions policy:group ...` runs a subset."""


def course(terrain: str) -> np.ndarray:
    segments = START + TERRAINS[terrain] + END
    if terrain == "downstairs":  # walk off a platform as high as the stairs are deep
        segments = [
            {"type": "stairs_up", "step_height": 0.9, "step_width": 0.31, "steps": 1},
            {"type": "flat", "length": 1.7},
            *TERRAINS[terrain],
            *END,
        ]
    columns, _ = course_from_segments(segments, CourseCfg().column_length, np.random.default_rng(0))
    return columns


def run_terrain(
    terrain: str,
    source: PolicySource,
    vx: float,
    delays: list[int],
    trials: int,
    device: str,
    conditions: tuple[tuple[str, str], ...] = CONDITIONS,
) -> tuple[list[dict], float]:
    """conditions x delays x trials on one terrain; returns rows and the mean gait period [s]."""
    columns = course(terrain)
    cfg = course_env_cfg(columns, source.env_cfg)
    course_end = cfg.terrain.course_end
    # Row 0 of the grid: no delay (the reference and the gait period); then every condition and delay.
    grid = [("none", "none", 0)] + [(p, g, d) for (p, g), d in itertools.product(conditions, delays)]
    num_envs = len(grid) * trials
    duration = course_end / vx * 1.5 + 3.0
    env = source_env(source, cfg, num_envs, vx, duration, device)
    steps = torch.tensor([d for _, _, d in grid], device=device).repeat_interleave(trials)
    no_columns = torch.zeros(env.num_obs, dtype=torch.bool, device=device)
    columns_mask = torch.stack(
        [delay_columns(env.obs_layout, (g,)) if g != "none" else no_columns for _, g, _ in grid]
    ).repeat_interleave(trials, dim=0)
    to_spinal = torch.tensor([p == "spinal" for p, _, _ in grid], device=device).repeat_interleave(trials)
    env.set_delays(steps, columns_mask, to_spinal, ~to_spinal & (steps > 0))
    policy = descending_policy(env, source, device)
    frequency = []  # the undelayed robots' CPG frequency, for the gait period
    walk = walk_course(
        env, policy, duration, course_end, lambda step, reached, fell: frequency.append(env.cpg.nu[:trials].mean())
    )
    success = walk.success().view(len(grid), trials).float().mean(dim=1)
    period = 2.0 * math.pi / torch.stack(frequency).mean().clamp(min=1e-6).item()
    rows = [
        {
            "terrain": terrain,
            "policy": p,
            "group": g,
            "delay_ms": d * round(env.dt * 1000),
            "delay_gait_share": round(d * env.dt / period, 3),
            "success": round(s, 3),
            "trials": trials,
        }
        for (p, g, d), s in zip(grid, success.tolist(), strict=True)
    ]
    return rows, period


def difference_rows(rows: list[dict], baseline: list[dict]) -> list[dict]:
    """rows minus baseline, cell by cell (same grid): the success the first pair gains over the second."""
    key = ("terrain", "policy", "group", "delay_ms")
    base = {tuple(r[k] for k in key): r["success"] for r in baseline}
    return [{**r, "success": round(r["success"] - base[tuple(r[k] for k in key)], 3)} for r in rows]


def plot(
    rows: list[dict], delays_ms: list[int], path: Path, title: str | None = None, difference: bool = False
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    terrains = list(dict.fromkeys(r["terrain"] for r in rows))
    trials = rows[0]["trials"] if rows else None
    run = {(r["policy"], r["group"]) for r in rows}
    policies = [p for p in ("spinal", "descending") if any(q == p for q, _ in run)]
    low, cmap, label = (-1, "RdBu", "success difference") if difference else (0, "RdYlGn", "success share")
    fig, axes = plt.subplots(
        len(terrains), len(policies), figsize=(max(5.5 * len(policies), 8.0), 1.9 * len(terrains) + 1.2), squeeze=False
    )
    image = None
    for i, terrain in enumerate(terrains):
        for j, policy in enumerate(policies):
            groups = [g for p, g in CONDITIONS if p == policy and (p, g) in run]
            cell = {(r["group"], r["delay_ms"]): r for r in rows if r["terrain"] == terrain and r["policy"] == policy}
            grid = np.array([[cell[(g, d)]["success"] for d in delays_ms] for g in groups])
            ax = axes[i, j]
            image = ax.imshow(grid, vmin=low, vmax=1, cmap=cmap, aspect="auto")
            ax.set_yticks(range(len(groups)), groups, fontsize=7)
            shares = [cell[(groups[0], d)]["delay_gait_share"] for d in delays_ms]
            ax.set_xticks(
                range(len(delays_ms)), [f"{d}\n{s:.0%}" for d, s in zip(delays_ms, shares, strict=True)], fontsize=6
            )
            for (y, x), value in np.ndenumerate(grid):
                ax.text(x, y, f"{value:+.1f}" if difference else f"{value:.1f}", ha="center", va="center", fontsize=8)
            ax.set_title(f"{terrain}: {policy} policy delayed", fontsize=8)
    fig.supxlabel("delay [ms] / share of the gait cycle", fontsize=8)
    of = f" of {trials} trials" if trials else ""
    title = title or f"success share{of} per cell (1.0 = every robot crossed the terrain)"
    fig.suptitle(textwrap.fill(title, 100), fontsize=9)  # two policy paths make a long title
    fig.tight_layout()
    if image is not None:
        fig.colorbar(image, ax=axes, shrink=0.6, label=label)
    save_figure(fig, path)


def main(argv: list[str] | None = None) -> list[dict]:
    parser = experiment_parser("python -m hiercpg.experiments.delays", __doc__)
    parser.add_argument(
        "--delays_ms", type=int, nargs="+", default=[10, 30, 50, 90, 170, 250, 330], help="delays (multiples of 10 ms)"
    )
    parser.add_argument("--terrains", nargs="+", default=list(TERRAINS), choices=list(TERRAINS), help="terrains")
    parser.add_argument("--trials", type=positive_int, default=5, help="robots per cell")
    parser.add_argument("--vx", type=float, default=0.9, help="commanded speed [m/s]")
    parser.add_argument(
        "--conditions",
        nargs="+",
        default=[f"{p}:{g}" for p, g in CONDITIONS],
        choices=[f"{p}:{g}" for p, g in CONDITIONS],
        help="delayed policy:sensor group pairs to run",
    )
    add_compare_args(parser, "run through the same grid; adds delays_difference.png (first - second)")
    args = parse_experiment_args(parser, argv, "delays")
    conditions = tuple(c for c in CONDITIONS if f"{c[0]}:{c[1]}" in args.conditions)  # the grid's order
    sources = policy_sources(args)
    if any(d <= 0 or d % 10 for d in args.delays_ms):
        fail("--delays_ms must be positive multiples of the 10 ms policy step")

    rows = []
    with one_line_errors():
        steps = [d // 10 for d in args.delays_ms]
        for terrain in args.terrains:
            for name, source in sources.items():
                torch.manual_seed(args.seed)  # every policy and terrain from the same draws, whatever ran before
                terrain_rows, period = run_terrain(
                    terrain, source, args.vx, steps, args.trials, args.device, conditions
                )
                terrain_rows = [{**row, "source": name} for row in terrain_rows]
                rows += terrain_rows
                for row in terrain_rows:
                    print_row(
                        row,
                        args.json,
                        f"{name:8s} {terrain:14s} {row['policy']:10s} {row['group']:7s} {row['delay_ms']:4d} ms "
                        f"({row['delay_gait_share']:.0%} of {period:.2f} s)  success {row['success']:.1f}",
                    )
    write_run_record(args)
    write_csv(args.out / "delays.csv", rows)
    delayed = {name: [r for r in rows if r["source"] == name and r["policy"] != "none"] for name in sources}
    plot(delayed["policy"], args.delays_ms, args.out / "delays.png")
    if args.compare:
        plot(delayed["compare"], args.delays_ms, args.out / "delays_compare.png")
        title = f"success of {args.policy.checkpoint} minus {sources['compare'].checkpoint}"
        difference = difference_rows(delayed["policy"], delayed["compare"])
        plot(difference, args.delays_ms, args.out / "delays_difference.png", title=title, difference=True)
    return rows


if __name__ == "__main__":
    main()
