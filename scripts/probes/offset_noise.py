"""Probe: how often robots fall under untrained descending policies of a given exploration std.

    python scripts/probes/offset_noise.py [--task a1_descending_climb] [--stds 0 0.25 0.5] [--device cpu]

At PPO's start the descending actor outputs ~0 and the action is that plus Gaussian noise of the init
std. This runs the task's env (curriculum levels as at the start of training) with raw actions
N(0, std^2) for 6 s of policy steps per std and prints the share of robots that fell at least once and
the falls per robot-minute.
"""

from __future__ import annotations

import argparse
import dataclasses

import torch

from hiercpg.registry import get_task
from hiercpg.sim import resolve_device


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="a1_descending_climb")
    parser.add_argument("--stds", type=float, nargs="+", default=[0.0, 0.25, 0.5])
    parser.add_argument("--num_envs", type=int, default=64)
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--device", default="cpu")
    args = parser.parse_args()
    device = resolve_device(args.device)
    task = get_task(args.task)
    for std in args.stds:
        torch.manual_seed(0)
        env = task.env_class(dataclasses.replace(task.make_env_cfg(), num_envs=args.num_envs), device)
        ever_fell = torch.zeros(args.num_envs, dtype=torch.bool, device=device)
        falls = 0
        steps = round(args.seconds / env.dt)
        with torch.inference_mode():
            for _ in range(steps):
                _, _, dones, extras = env.step(std * torch.randn(args.num_envs, env.num_actions, device=device))
                fell = dones & ~extras["time_outs"]
                ever_fell |= fell
                falls += int(fell.sum())
        per_minute = falls / (args.num_envs * args.seconds / 60.0)
        share = ever_fell.float().mean().item()
        print(f"std={std:.2f}: {share:.0%} of robots fell, {per_minute:.2f} falls per robot-minute", flush=True)


if __name__ == "__main__":
    main()
