"""Evaluate a policy: velocity tracking and falls at fixed commanded speeds.

    python -m hiercpg.eval --task a1_spinal --checkpoint PATH [--num_envs 100] [--duration 20]
                           [--vx 0.5 1.0 1.5 2.0] [--device D] [--json] [--solver_iterations N]

For each speed, num_envs robots start from randomised stances and run the deterministic policy
(no observation noise, no pushes) for `duration` seconds. Per robot, the forward velocity is its
progress along its own heading between `--warmup` seconds and the end, divided by the time; robots
that fell are counted in `falls` and left out of the velocity figures.
Printed per speed: vx, mean_vx, abs_err = mean |v - v_cmd|, falls, num_envs.
"""

from __future__ import annotations

import dataclasses
import functools

import torch

from hiercpg import committed_policy, overrides
from hiercpg.cli import (
    ArgumentParser,
    add_config_overrides,
    config_overrides,
    fail,
    one_line_errors,
    positive_float,
    positive_int,
    print_row,
)
from hiercpg.envs.config import CommandCfg, EnvCfg


def eval_env_cfg(base: EnvCfg, num_envs: int, vx: float, duration: float) -> EnvCfg:
    """The task's env with a fixed command, no observation noise, no pushes and episodes longer than the run.

    A randomised task (the robust variant) still draws its robots (masses, friction, gains): those are the
    robots it is meant for; only the pushes go, which would measure recovery rather than tracking.
    """
    return dataclasses.replace(
        base,
        num_envs=num_envs,
        randomization=dataclasses.replace(base.randomization, push_interval_s=None),
        episode_length_s=duration + 1.0,
        commands=CommandCfg(
            vx_range=(vx, vx), vy_range=(0.0, 0.0), yaw_rate_range=(0.0, 0.0), resampling_time_s=duration + 1.0
        ),
        observations=dataclasses.replace(base.observations, add_noise=False),
    )


def evaluate_speed(env, policy, duration: float, warmup: float) -> dict:
    """Run one fixed-command evaluation on an env whose command ranges are a single speed."""
    steps = round(duration / env.dt)
    warmup_steps = round(warmup / env.dt)
    fallen = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)
    progress = torch.zeros(env.num_envs, device=env.device)
    obs = env.get_observations()
    for step in range(steps):
        obs, _, dones, extras = env.step(policy(obs))
        fallen |= dones & ~extras["time_outs"]
        if step >= warmup_steps:
            progress += env.state.base_displacement_b[:, 0]
    vx_cmd = env.commands[0, 0].item()
    standing = ~fallen
    velocity = progress / ((steps - warmup_steps) * env.dt)
    if standing.any():
        mean_vx = velocity[standing].mean().item()
        abs_err = (velocity[standing] - vx_cmd).abs().mean().item()
    else:
        mean_vx = abs_err = float("nan")
    return {
        "vx": round(vx_cmd, 3),
        "mean_vx": round(mean_vx, 4),
        "abs_err": round(abs_err, 4),
        "falls": int(fallen.sum().item()),
        "num_envs": env.num_envs,
    }


def main(argv: list[str] | None = None) -> list[dict]:
    """Print one line (or JSON object) per commanded speed; returns the rows."""
    parser = ArgumentParser(prog="python -m hiercpg.eval", description=__doc__)
    parser.add_argument("--task", default="a1_spinal", help="registered task name")
    parser.add_argument("--checkpoint", help="training checkpoint or exported actor (default: the committed policy)")
    parser.add_argument("--num_envs", type=positive_int, default=100, help="robots per speed")
    parser.add_argument("--duration", type=positive_float, default=20.0, help="seconds per speed")
    parser.add_argument("--warmup", type=float, default=2.0, help="seconds before velocity is measured")
    parser.add_argument("--vx", type=float, nargs="+", default=[0.5, 1.0, 1.5, 2.0], help="commanded speeds [m/s]")
    parser.add_argument("--device", default=None, help="cpu, cuda or cuda:N (default: cuda if present)")
    parser.add_argument("--json", action="store_true", help="one JSON object per row")
    parser.add_argument("--seed", type=int, default=0, help="seed of the starts and observation noise")
    add_config_overrides(parser)
    args = parser.parse_args(argv)
    if not 0 <= args.warmup < args.duration:
        fail(f"--warmup ({args.warmup}) must be in [0, --duration ({args.duration}))")
    with one_line_errors():
        return _evaluate(args)


def _evaluate(args) -> list[dict]:
    from hiercpg.rl.policy import act
    from hiercpg.sim import resolve_device
    from hiercpg.tasks import get_task

    task = get_task(args.task)
    device = resolve_device(args.device)
    checkpoint = args.checkpoint or str(committed_policy(task.name))
    torch.manual_seed(args.seed)
    rows = []
    actor = None
    for vx in args.vx:
        base = overrides.apply(task.make_env_cfg(), overrides.split(config_overrides(args), ["env"])["env"])
        cfg = eval_env_cfg(base, args.num_envs, vx, args.duration)
        env = task.make_env(cfg, device)
        actor = actor or task_policy(task, env, checkpoint, device)
        row = evaluate_speed(env, functools.partial(act, actor), args.duration, args.warmup)
        cap = {} if args.solver_iterations is None else {"solver_iterations_cap": args.solver_iterations}
        rows.append({**row, "seed": args.seed, **cap})
        print_row(
            rows[-1],
            args.json,
            f"vx={row['vx']:.2f} m/s  mean_vx={row['mean_vx']:.3f}  |v-v_cmd|={row['abs_err']:.3f}  "
            f"falls={row['falls']}/{row['num_envs']}",
        )
    return rows


def task_policy(task, env, checkpoint: str, device: str):
    """The task's actor loaded from a checkpoint, reading the env's 'policy' observation group."""
    from hiercpg.rl.policy import load_actor

    return load_actor(
        checkpoint,
        env.get_observations(),
        ["policy"],
        env.num_actions,
        task.make_train_cfg(),
        task.name,
        device,
        env.policy_contract(),
    )


if __name__ == "__main__":
    main()
