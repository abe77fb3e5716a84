"""Probe: how far from its trunk each robot touches the curriculum's box pool, and how often the trunk does.

    python scripts/probes/box_reach.py [random|policy] [num_envs] [steps]

The pool (CurriculumTerrainCfg.window_columns boxes a side, from window_behind metres behind the trunk)
only has to cover the boxes a robot can touch. On the climbing curriculum, levels spread over 0..9, for
`steps` policy steps: "random" drives the descending actions with noise of std 2 (robots stumble and fall:
the worst case), "policy" the committed climbing actor. Prints the x of every box contact relative to its
trunk (min, percentiles, max), each column of the window's share of the contacts, and how many box
contacts are the trunk's (box-box pairs: the only ones MuJoCo Warp collides by GJK/EPA here).
"""

from __future__ import annotations

import dataclasses
import sys

import mujoco
import numpy as np
import torch

from hiercpg import committed_policy
from hiercpg.eval import task_policy
from hiercpg.registry import get_task
from hiercpg.sim import SimulationCfg


def main() -> None:
    mode = sys.argv[1] if len(sys.argv) > 1 else "random"
    num_envs = int(sys.argv[2]) if len(sys.argv) > 2 else 64
    steps = int(sys.argv[3]) if len(sys.argv) > 3 else 400
    task = get_task("a1_descending_climb")
    cfg = task.make_env_cfg()
    cfg = dataclasses.replace(cfg, num_envs=num_envs, sim=SimulationCfg(nconmax=96, njmax=512))
    env = task.env_class(cfg, "cpu")
    torch.manual_seed(0)
    levels = torch.arange(num_envs) % env.terrain.cfg.num_levels
    env.terrain.load_training_state({"types": env.terrain.types, "levels": levels})
    policy = task_policy(task, env, str(committed_policy(task.name)), "cpu") if mode == "policy" else None
    model, data = env.sim.mj_model, env.sim.data
    box_ids = env.terrain._box_ids.numpy()
    window = box_ids.size // 2
    column_of = {int(g): k % window for k, g in enumerate(box_ids)}
    trunk = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "trunk")
    offsets, columns, trunk_contacts = [], [], 0
    obs = env.get_observations()
    for _ in range(steps):
        actions = policy(obs) if policy else torch.randn(num_envs, env.num_actions) * 2.0
        obs, *_ = env.step(actions)
        count = int(data.nacon.numpy()[0])
        geoms = data.contact.geom.numpy()[:count]
        worlds = data.contact.worldid.numpy()[:count]
        pos_x = data.contact.pos.numpy()[:count, 0]
        trunk_x = env.sim.qpos[:, 0].numpy()
        for (g1, g2), world, x in zip(geoms, worlds, pos_x, strict=True):
            box = g1 if int(g1) in column_of else g2 if int(g2) in column_of else None
            if box is None:
                continue
            offsets.append(x - trunk_x[world])
            columns.append(column_of[int(box)])
            trunk_contacts += int(trunk in (g1, g2))
    offsets = np.array(offsets)
    share = np.bincount(columns, minlength=window) / max(len(columns), 1)
    print(f"{mode}, {num_envs} envs, {steps} steps: {offsets.size} box contacts, {trunk_contacts} of them the trunk's")
    print(
        "x - trunk x [m]: min {:.3f}, 0.1% {:.3f}, 50% {:.3f}, 99.9% {:.3f}, max {:.3f}".format(
            offsets.min(), *np.percentile(offsets, [0.1, 50, 99.9]), offsets.max()
        )
    )
    print("share of contacts per window column:", " ".join(f"{s:.4f}" for s in share))


if __name__ == "__main__":
    main()
