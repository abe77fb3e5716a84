"""Probe: constraint-solver iterations against the solver tolerance, and what the tolerance does to tracking.

    python scripts/probes/solver_tolerance.py [num_envs] [tolerance ...] [--iterations CAP ...]

On a GPU, MuJoCo Warp's solver loop (a graph `capture_while`) runs until the slowest world of the batch has
converged, so a substep costs the batch's *most* iterations, not their mean. For each tolerance (the
engine's opt.tolerance, set after put_model, which raises MuJoCo's default 1e-8 to 1e-6), the committed
phase-1 policy walks at 0.5 / 1.0 / 1.5 / 2.0 m/s (hiercpg.eval's setup, 6 s each), then random actions
(std 2, falls included) run 300 steps. The last substep's iterations of every world are recorded
before each action. Printed per tolerance and load: the mean per world, the mean of the batch's most, the
histogram of iterations per world (1 .. the model's cap), and the batch's most expected at 4096 and 16384
worlds from that histogram (worlds taken as independent draws: E[max] = sum_k 1 - F(k-1)^N); then the
policy's mean |v - v_cmd| and falls per speed. Each `--iterations` cap (SimulationCfg.solver_iterations,
the MJCF's cap is 10) runs the same at the default tolerance: what a bounded solver loop does to tracking.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools

import numpy as np
import torch

from hiercpg import committed_policy
from hiercpg.eval import eval_env_cfg, evaluate_speed, task_policy
from hiercpg.registry import get_task
from hiercpg.rl.policy import act
from hiercpg.sim import resolve_device


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("num_envs", type=int, nargs="?", default=32)
    parser.add_argument("tolerances", type=float, nargs="*")
    parser.add_argument("--iterations", type=int, nargs="+", default=[], help="solver iteration caps")
    args = parser.parse_args()
    num_envs = args.num_envs
    tolerances = args.tolerances or ([] if args.iterations else [1e-6, 1e-5, 1e-4, 1e-3])
    settings = [(t, None) for t in tolerances] + [(1e-6, cap) for cap in args.iterations]
    device = resolve_device("cpu")
    task = get_task("a1_spinal")

    def make_env(cfg, tolerance: float, cap: int | None):
        if cap is not None:
            cfg = dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, solver_iterations=cap))
        env = task.env_class(cfg, device)
        env.sim.model.opt.tolerance.fill_(tolerance)
        return env

    for tolerance, cap in settings:
        walking, errors = [], []
        for vx in (0.5, 1.0, 1.5, 2.0):
            torch.manual_seed(0)
            env = make_env(eval_env_cfg(task.make_env_cfg(), num_envs, vx, 6.0), tolerance, cap)
            actor = task_policy(task, env, str(committed_policy(task.name)), device)
            row = evaluate_speed(env, _counting(env, functools.partial(act, actor), walking), 6.0, 2.0)
            errors.append(f"{vx}: {row['abs_err']:.3f} ({row['falls']} falls)")
        torch.manual_seed(0)
        env = make_env(dataclasses.replace(task.make_env_cfg(), num_envs=num_envs), tolerance, cap)
        random = []
        shape = (env.num_envs, env.num_actions)
        step = _counting(env, lambda obs, shape=shape: torch.randn(shape) * 2.0, random)
        obs = env.get_observations()
        for _ in range(300):
            obs = env.step(step(obs))[0]
        most = int(env.sim.model.opt.iterations)
        print(f"tolerance {tolerance:g}, iterations cap {most}:")
        print(f"  walking: {_summary(walking, most)}")
        print(f"  random actions: {_summary(random, most)}")
        print(f"  |v - v_cmd| per speed: {'; '.join(errors)}", flush=True)


def _counting(env, policy, record: list):
    """The policy, recording the last substep's solver iterations of every world before each action."""

    def counted(obs):
        record.append(np.asarray(env.sim.data.solver_niter.numpy()).copy())
        return policy(obs)

    return counted


def _summary(record: list, cap: int) -> str:
    niter = np.stack(record[1:])  # (steps, worlds); the first entry is before any step
    most = niter.max(axis=1)
    counts = np.bincount(niter.ravel(), minlength=cap + 1)[1 : cap + 1]
    cdf = np.cumsum(counts) / counts.sum()  # F(k) for k = 1 .. cap
    expected = {n: 1 + float(np.sum(1.0 - cdf[:-1] ** n)) for n in (4096, 16384)}  # E[max] = sum_k P(max >= k)
    return (
        f"per world {niter.mean():.2f}, batch's most {most.mean():.2f} (max {most.max()}); "
        f"expected most at 4096 / 16384 worlds {expected[4096]:.2f} / {expected[16384]:.2f}; "
        f"histogram 1..{cap}: {counts.tolist()}"
    )


if __name__ == "__main__":
    main()
