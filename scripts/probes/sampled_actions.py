"""Probe: a policy's speed with its mean action (as evaluated) against actions sampled as in training.

    python scripts/probes/sampled_actions.py [checkpoint] [task] [num_envs] [duration]

PPO trains on actions drawn around the mean with the actor's std (capped at 1 in network units, where the
entropy bonus keeps it), while hiercpg.eval and sim2sim run the mean. If the policy's speed differs between
the two, part of what the evaluation measures is that gap, not the policy's aim. hiercpg.eval's setup (a
fixed command, no observation noise, no pushes, the task's randomised robots), seed 0 for both modes.
Printed per mode and speed: hiercpg.eval's row.
"""

from __future__ import annotations

import functools
import sys

import torch

from hiercpg.eval import eval_env_cfg, evaluate_speed, task_policy
from hiercpg.registry import get_task
from hiercpg.rl.policy import act


def main() -> None:
    checkpoint = sys.argv[1] if len(sys.argv) > 1 else "resources/policies/beyond/a1_spinal_robust.pt"
    task = get_task(sys.argv[2] if len(sys.argv) > 2 else "a1_spinal_robust")
    num_envs = int(sys.argv[3]) if len(sys.argv) > 3 else 16
    duration = float(sys.argv[4]) if len(sys.argv) > 4 else 10.0
    for mode in ("mean", "sampled"):
        torch.manual_seed(0)
        actor = None
        for vx in (0.5, 1.0, 1.5, 2.0):
            env = task.env_class(eval_env_cfg(task.make_env_cfg(), num_envs, vx, duration), "cpu")
            actor = actor or task_policy(task, env, checkpoint, "cpu")
            policy = functools.partial(act_as, actor, mode == "sampled")
            print(mode, evaluate_speed(env, policy, duration, 2.0), flush=True)


def act_as(actor, sample: bool, obs) -> torch.Tensor:
    """The actor's mean action, or one drawn around it with the actor's std as PPO draws them."""
    with torch.inference_mode():
        mean = act(actor, obs)
    return mean + actor.distribution.std_param * torch.randn_like(mean) if sample else mean


if __name__ == "__main__":
    main()
