"""Probe: the most contacts and constraint rows one world uses on the box terrain (for nconmax / njmax).

    python scripts/probes/contacts.py course|curriculum

Random descending actions (std 2, so robots stumble and fall: the worst case) for 400 policy steps,
with generous buffers; prints the maxima over worlds and steps.
"""

from __future__ import annotations

import dataclasses
import json
import sys

import numpy as np
import torch

from hiercpg import RESOURCES_DIR
from hiercpg.envs.descending_env import DescendingEnv
from hiercpg.experiments.common import course_env_cfg, hierarchy_env
from hiercpg.sim import SimulationCfg, resolve_device
from hiercpg.tasks import a1_descending
from hiercpg.terrain.courses import course_from_segments


def main() -> None:
    which = sys.argv[1] if len(sys.argv) > 1 else "course"
    device = resolve_device("cpu")
    generous = SimulationCfg(nconmax=96, njmax=512)
    if which == "course":
        segments = json.loads((RESOURCES_DIR / "courses" / "paper_course.json").read_text())
        columns, _ = course_from_segments(segments, 0.31, np.random.default_rng(0))
        env = hierarchy_env(
            dataclasses.replace(course_env_cfg(columns, a1_descending.env_cfg()), sim=generous),
            8,
            1.0,
            20.0,
            device,
            None,
        )
    else:
        env = DescendingEnv(dataclasses.replace(a1_descending.env_cfg(), num_envs=20, sim=generous), device)
    data = env.sim.data
    most_contacts = most_rows = 0
    torch.manual_seed(0)
    for _ in range(400):
        env.step(torch.randn(env.num_envs, 8) * 2.0)
        count = int(data.nacon.numpy()[0])
        per_world = np.bincount(data.contact.worldid.numpy()[:count], minlength=env.num_envs)
        most_contacts = max(most_contacts, int(per_world.max()))
        most_rows = max(most_rows, int(data.nefc.numpy().max()))
    print(f"{which}: at most {most_contacts} contacts and {most_rows} constraint rows in one world")


if __name__ == "__main__":
    main()
