"""Probe: how the committed spinal policy's CPG commands change with trunk pitch and with a stall.

    python scripts/probes/spinal_pitch.py [--device cpu]

Walks 16 robots on flat ground at 1 m/s for 1.5 s, then feeds the policy the same observations with the
projected gravity of a pitched trunk (nose up = climbing stairs) or with zero base velocity (a stalled
robot), and prints the mean mu (amplitude; step length 0.15 * (mu - 1) m) and nu (frequency) it outputs.
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import torch
from tensordict import TensorDict

from hiercpg import committed_policy
from hiercpg.registry import get_task
from hiercpg.rl.policy import load_actor
from hiercpg.sim import resolve_device


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--device", default="cpu")
    device = resolve_device(parser.parse_args().device)
    task = get_task("a1_spinal")
    env = task.env_class(dataclasses.replace(task.make_env_cfg(), num_envs=16), device)
    actor = load_actor(
        committed_policy("a1_spinal"), env.get_observations(), ["policy"], 8, task.make_train_cfg(), task.name, device
    )
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(150):
            env.commands[:, 0] = 1.0
            obs, *_ = env.step(actor(obs))
        base = obs["policy"].clone()
        gravity, velocity = env.obs_layout.slices["projected_gravity"], env.obs_layout.slices["base_lin_vel"]

        def commands(policy_obs: torch.Tensor) -> tuple[float, float]:
            mapped, _ = env.spinal_map(actor(TensorDict({"policy": policy_obs}, batch_size=[policy_obs.shape[0]])))
            mu, nu = env.spinal_map.block(mapped, "mu"), env.spinal_map.block(mapped, "nu")
            return mu.mean().item(), nu.mean().item() / (2 * math.pi)

        print("condition                 mu     nu [Hz]")
        print(f"walking, level          {commands(base)[0]:.3f}  {commands(base)[1]:.2f}")
        for degrees in (10, 20, 30):
            for name, sign in (("nose up  ", -1.0), ("nose down", 1.0)):
                pitched = base.clone()
                # MuJoCo's pitch about +y tips the nose down; gravity in the body frame is (sin p, 0, -cos p).
                p = sign * math.radians(degrees)
                pitched[:, gravity] = torch.tensor([math.sin(p), 0.0, -math.cos(p)], device=device)
                mu, nu = commands(pitched)
                print(f"{name} {degrees:2d} deg         {mu:.3f}  {nu:.2f}")
        stalled = base.clone()
        stalled[:, velocity] = 0.0
        mu, nu = commands(stalled)
        print(f"stalled (v = 0)         {mu:.3f}  {nu:.2f}")


if __name__ == "__main__":
    main()
