"""Sensors on the last substep only vs every substep (SimulationCfg.sensors_every_substep): two envs of one
task, same actions and same torch seed before each step; prints the largest difference of qpos, sensordata
and the policy observation over the steps (0 on the CPU: the physics does not read the sensors).

    python scripts/probes/sensors_last.py [--task a1_descending_climb] [--steps 60] [--num_envs 8]
"""

from __future__ import annotations

import argparse
import dataclasses

import torch

from hiercpg.registry import get_task


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", default="a1_spinal")
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--num_envs", type=int, default=8)
    parser.add_argument("--device", default="cpu")
    args = parser.parse_args()
    task = get_task(args.task)
    envs = []
    for every in (True, False):
        cfg = task.make_env_cfg()
        sim = dataclasses.replace(cfg.sim, sensors_every_substep=every)
        torch.manual_seed(0)
        envs.append(task.env_class(dataclasses.replace(cfg, num_envs=args.num_envs, sim=sim), args.device))
    actions = torch.Generator().manual_seed(1)
    worst = {"qpos": 0.0, "sensordata": 0.0, "obs": 0.0}
    for step in range(args.steps):
        action = (torch.randn(args.num_envs, envs[0].num_actions, generator=actions) * 2).to(args.device)
        seen = []
        for env in envs:
            torch.manual_seed(100 + step)  # the same observation noise and resampling draws in both
            obs = env.step(action)[0]["policy"]
            seen.append({"qpos": env.sim.qpos.clone(), "sensordata": env.sim.sensordata.clone(), "obs": obs.clone()})
        for name in worst:
            worst[name] = max(worst[name], (seen[0][name] - seen[1][name]).abs().max().item())
    print(f"{args.task}, {args.steps} steps, max |every substep - last substep|: {worst}")


if __name__ == "__main__":
    main()
