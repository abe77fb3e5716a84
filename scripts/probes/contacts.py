"""Probe: the most contacts and constraint rows one world uses (njmax is a cap per world), what the shared
contact pool holds per world on average (nconmax sizes it, nconmax * num_envs, for contacts and broadphase
pairs alike), and the most contacts one contact sensor matches (MuJoCo Warp's contact_sensor_maxmatch).

    python scripts/probes/contacts.py course|curriculum|climb|flat [num_envs]

Random actions (std 2, so robots stumble and fall: the worst case) for 400 policy steps, with generous
buffers; prints the maxima over worlds and steps, and the pool's mean and most use per world.
"""

from __future__ import annotations

import dataclasses
import json
import sys

import mujoco
import numpy as np
import torch

from hiercpg import RESOURCES_DIR
from hiercpg.envs.descending_env import DescendingEnv
from hiercpg.envs.legged_env import LeggedEnv
from hiercpg.experiments.common import course_env_cfg, hierarchy_env
from hiercpg.sim import SimulationCfg, resolve_device
from hiercpg.tasks import a1_descending, a1_descending_climb, a1_spinal
from hiercpg.terrain.courses import course_from_segments


def main() -> None:
    which = sys.argv[1] if len(sys.argv) > 1 else "course"
    num_envs = int(sys.argv[2]) if len(sys.argv) > 2 else (8 if which == "course" else 20)
    device = resolve_device("cpu")
    generous = SimulationCfg(nconmax=96, njmax=512)
    if which == "course":
        segments = json.loads((RESOURCES_DIR / "courses" / "paper_course.json").read_text())
        columns, _ = course_from_segments(segments, 0.31, np.random.default_rng(0))
        env = hierarchy_env(
            dataclasses.replace(course_env_cfg(columns, a1_descending.env_cfg()), sim=generous),
            num_envs,
            1.0,
            20.0,
            device,
            None,
        )
    elif which == "flat":
        env = LeggedEnv(dataclasses.replace(a1_spinal.env_cfg(), num_envs=num_envs, sim=generous), device)
    else:
        task = a1_descending_climb if which == "climb" else a1_descending
        env = DescendingEnv(dataclasses.replace(task.env_cfg(), num_envs=num_envs, sim=generous), device)
    data = env.sim.data
    sensor_geoms = _sensor_geoms(env.sim.mj_model)
    most_contacts = most_rows = 0
    most_matches = dict.fromkeys(sensor_geoms, 0)
    pool = []  # (contacts, broadphase pairs) per world, each step
    torch.manual_seed(0)
    for _ in range(400):
        env.step(torch.randn(env.num_envs, env.num_actions) * 2.0)
        count = int(data.nacon.numpy()[0])
        pool.append((count / env.num_envs, int(data.ncollision.numpy()[0]) / env.num_envs))
        per_world = np.bincount(data.contact.worldid.numpy()[:count], minlength=env.num_envs)
        most_contacts = max(most_contacts, int(per_world.max()))
        most_rows = max(most_rows, int(data.nefc.numpy().max()))
        geoms, worlds = data.contact.geom.numpy()[:count], data.contact.worldid.numpy()[:count]
        for name, ids in sensor_geoms.items():
            touching = np.isin(geoms, ids).any(axis=1)
            most_matches[name] = max(most_matches[name], int(np.bincount(worlds[touching], minlength=1).max()))
    print(f"{which}: at most {most_contacts} contacts and {most_rows} constraint rows in one world")
    print(f"{which}: most contacts one sensor matched in one world: {most_matches}")
    mean, most = np.mean(pool, axis=0), np.max(pool, axis=0)
    print(
        f"{which}: the pool per world, {env.num_envs} worlds: contacts mean {mean[0]:.2f} (most {most[0]:.2f} in a "
        f"step), broadphase pairs mean {mean[1]:.2f} (most {most[1]:.2f})"
    )


def _sensor_geoms(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    """Each contact sensor's geoms (its geom1, or every geom of its body1)."""
    geoms = {}
    for sensor in range(model.nsensor):
        if model.sensor_type[sensor] != mujoco.mjtSensor.mjSENS_CONTACT:
            continue
        objtype, objid = model.sensor_objtype[sensor], model.sensor_objid[sensor]
        is_geom = objtype == mujoco.mjtObj.mjOBJ_GEOM
        ids = np.array([objid]) if is_geom else np.flatnonzero(model.geom_bodyid == objid)
        geoms[mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SENSOR, sensor)] = ids
    return geoms


if __name__ == "__main__":
    main()
