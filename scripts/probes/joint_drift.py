"""Probe: how far phase 3's spinal head moves from its phase-1 weights, with and without the trust region.

    python scripts/probes/joint_drift.py [--anchors 0 1] [--iterations 20] [--num_envs 40] [--device cpu]

Trains a1_joint from the committed actors for a few iterations per anchor weight (same seed) and prints,
after each PPO update, |w - w_1| over the spinal head (JointActor.spinal_drift) and the relative change.
"""

from __future__ import annotations

import argparse
import dataclasses

import torch

from hiercpg.registry import get_task
from hiercpg.rl.runner import Runner


def drift_curve(anchor: float, iterations: int, num_envs: int, device: str) -> list[tuple[float, float]]:
    task = get_task("a1_joint")
    train_cfg = task.make_train_cfg()
    kwargs = tuple((k, anchor if k == "anchor" else v) for k, v in train_cfg.policy.actor_kwargs)
    train_cfg = dataclasses.replace(train_cfg, policy=dataclasses.replace(train_cfg.policy, actor_kwargs=kwargs))
    torch.manual_seed(0)
    env = task.env_class(dataclasses.replace(task.make_env_cfg(), num_envs=num_envs), device)
    runner = Runner(env, train_cfg.to_rsl_rl(), task.name, log_dir=None, device=device)
    actor = runner.alg.actor
    norm = torch.sqrt(sum(p.detach().square().sum() for p in actor.mlp.spinal.parameters())).item()
    curve = []
    for _ in range(iterations):
        runner.learn(1)
        drift = actor.spinal_drift().item()
        curve.append((drift, drift / norm))
    return curve


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--anchors", type=float, nargs="+", default=[0.0, 1.0])
    parser.add_argument("--iterations", type=int, default=20)
    parser.add_argument("--num_envs", type=int, default=40)
    parser.add_argument("--device", default="cpu")
    args = parser.parse_args()
    for anchor in args.anchors:
        curve = drift_curve(anchor, args.iterations, args.num_envs, args.device)
        cells = ", ".join(f"{d:.3f}" for d, _ in curve[:: max(1, len(curve) // 5)])
        print(f"anchor={anchor:g}: |w - w_1| {cells} ... {curve[-1][0]:.3f} ({curve[-1][1]:.1%} of |w_1|)", flush=True)


if __name__ == "__main__":
    main()
