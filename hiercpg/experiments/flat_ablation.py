"""Flat-terrain ablation (Fig. 3): the descending policy is switched off at t = 5 s and on again at t = 10 s.

    python -m hiercpg.experiments.flat_ablation [--checkpoint <descending policy>] [--spinal_checkpoint FILE]
        [--vx 0.5 1.0 1.5 2.0] [--num_envs 20] [--device D] [--json] [--out docs/experiments]

Off means zero offsets (x_off = z_off = 0), i.e. the spinal policy alone drives the CPG. Per speed it
prints the mean forward velocity with the descending policy on (2-5 s) and off (6-10 s, after 1 s to
settle) and their difference, and the falls before, while and after the policy is off; writes
flat_ablation.csv, flat_ablation_trace.csv (velocities for every speed; front-right foot x, z of robot 0
at the speed nearest 1.0 m/s) and flat_ablation.png.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import torch

from hiercpg.cli import one_line_errors, positive_int, print_row
from hiercpg.experiments.common import (
    FootTrace,
    PolicySource,
    descending_policy,
    experiment_parser,
    parse_experiment_args,
    save_figure,
    source_env,
    write_csv,
    write_run_record,
)
from hiercpg.rl.policy import act
from hiercpg.terrain import FlatTerrainCfg

OFF, ON_AGAIN, DURATION = 5.0, 10.0, 15.0


def run_speed(
    vx: float, num_envs: int, source: PolicySource, device: str, trace_foot: bool
) -> tuple[dict, list[dict], list[dict]]:
    """One speed: the summary row, the mean velocity over time, and robot 0's FR foot trace (if asked)."""
    cfg = dataclasses.replace(source.env_cfg, terrain=FlatTerrainCfg())
    env = source_env(source, cfg, num_envs, vx, DURATION, device)
    policy = descending_policy(env, source, device)
    trace = FootTrace(env, 0, ("FR",))
    velocity = []
    fell = torch.zeros(num_envs, dtype=torch.bool, device=device)
    fall_time = torch.full((num_envs,), float("nan"), device=device)  # when each robot first fell
    obs = env.get_observations()
    for step in range(round(DURATION / env.dt)):
        t = step * env.dt
        actions = act(policy, obs)
        if OFF <= t < ON_AGAIN:
            actions = actions.clone()
            actions[:, env.offset_actions] = 0.0  # descending switched off: zero offsets (raw 0)
        obs, _, dones, extras = env.step(actions)
        fall_time = torch.where(dones & ~extras["time_outs"] & ~fell, t + env.dt, fall_time)
        fell |= dones & ~extras["time_outs"]
        velocity.append(env.state.base_lin_vel_b[:, 0].clone())
        if trace_foot:
            trace.record(t + env.dt)
    v = torch.stack(velocity)  # (steps, envs)
    times = (torch.arange(v.shape[0]) + 1) * env.dt
    standing = ~fell

    def window(a: float, b: float) -> float:
        inside = (times > a) & (times <= b)
        return v[inside][:, standing].mean().item() if standing.any() else float("nan")

    on, off = window(2.0, OFF), window(OFF + 1.0, ON_AGAIN)
    row = {
        "vx": vx,
        "mean_vx_on": round(on, 4),
        "mean_vx_off": round(off, 4),
        "change": round(off - on, 4),
        "falls": int(fell.sum()),
        "falls_before_off": int((fall_time < OFF).sum()),
        "falls_while_off": int(((fall_time >= OFF) & (fall_time < ON_AGAIN)).sum()),
        "falls_after_on": int((fall_time >= ON_AGAIN).sum()),
        "num_envs": num_envs,
    }
    mean = v[:, standing].mean(dim=1)
    velocity_rows = [{"t": round(float(t), 3), f"vx_{vx}": float(m)} for t, m in zip(times, mean, strict=True)]
    return row, velocity_rows, trace.rows


def plot(velocities: dict[float, list[dict]], foot: list[dict], foot_vx: float, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for vx, rows in velocities.items():
        t = [r["t"] for r in rows]
        axes[0].plot(t, [r[f"vx_{vx}"] for r in rows], lw=1, label=f"{vx} m/s")
        axes[0].axhline(vx, color="gray", lw=0.6, ls="--")
    axes[0].set_ylabel("forward velocity [m/s]")
    axes[0].legend(fontsize=7, ncol=4)
    t = np.array([r["t"] for r in foot])
    for ax, axis in zip(axes[1:], ("z", "x"), strict=True):
        ax.plot(t, [r[f"FR_{axis}_spinal"] for r in foot], color="darkorange", lw=1, label="spinal")
        ax.plot(t, [r[f"FR_{axis}_desc"] for r in foot], color="tab:blue", lw=1, label="descending")
        ax.plot(t, [r[f"FR_{axis}_exec"] for r in foot], "g:", lw=1.2, label="executed")
        ax.set_ylabel(f"FR {axis} [m] ({foot_vx} m/s)")
    axes[1].legend(fontsize=7, ncol=3)
    for ax in axes:
        ax.axvspan(OFF, ON_AGAIN, color="gray", alpha=0.12, lw=0)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s] (shaded: descending policy off)")
    fig.tight_layout()
    save_figure(fig, path)


def main(argv: list[str] | None = None) -> list[dict]:
    parser = experiment_parser("python -m hiercpg.experiments.flat_ablation", __doc__)
    parser.add_argument("--vx", type=float, nargs="+", default=[0.5, 1.0, 1.5, 2.0], help="commanded speeds [m/s]")
    parser.add_argument("--num_envs", type=positive_int, default=20, help="robots per speed")
    args = parse_experiment_args(parser, argv, "flat_ablation")

    with one_line_errors():
        foot_vx = min(args.vx, key=lambda v: abs(v - 1.0))
        rows, velocities, foot = [], {}, []
        for vx in args.vx:
            row, velocities[vx], trace = run_speed(vx, args.num_envs, args.policy, args.device, vx == foot_vx)
            foot = trace or foot
            rows.append(row)
            print_row(
                row,
                args.json,
                f"vx={vx:.2f}  on={row['mean_vx_on']:.3f}  off={row['mean_vx_off']:.3f}  "
                f"change={row['change']:+.3f} m/s  falls={row['falls']}/{row['num_envs']} (before/while/after off: "
                f"{row['falls_before_off']}/{row['falls_while_off']}/{row['falls_after_on']})",
            )
    write_run_record(args)
    write_csv(args.out / "flat_ablation.csv", rows)
    write_csv(args.out / "flat_ablation_trace.csv", foot)
    plot(velocities, foot, foot_vx, args.out / "flat_ablation.png")
    return rows


if __name__ == "__main__":
    main()
