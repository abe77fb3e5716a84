"""The robot model the env is built on: compiled from its MJCF with the terrain, checked for the layout
the env indexes (joint order, adjacent foot sensors)."""

from __future__ import annotations

import itertools

import mujoco

from hiercpg import RESOURCES_DIR
from hiercpg.cpg import JOINT_NAMES, LEG_NAMES
from hiercpg.envs.config import EnvCfg
from hiercpg.terrain import Terrain


def build_model(cfg: EnvCfg, terrain: Terrain) -> mujoco.MjModel:
    """The robot MJCF with the task's physics dt and the terrain's geoms."""
    spec = mujoco.MjSpec.from_file(str(RESOURCES_DIR / cfg.robot_xml))
    spec.option.timestep = cfg.physics_dt
    terrain.add_to_spec(spec)
    return spec.compile()


def check_joint_order(model: mujoco.MjModel) -> None:
    """qpos/ctrl are indexed as a free joint then JOINT_NAMES (FR, FL, RR, RL; hip, thigh, calf)."""
    names = tuple(model.joint(i).name for i in range(1, model.njnt))
    if names != JOINT_NAMES or model.nu != len(JOINT_NAMES) or model.nq != 7 + len(JOINT_NAMES):
        raise ValueError(f"the robot model must have a free joint then joints {JOINT_NAMES}; found {names}")


def foot_sensor_columns(sensor_slice) -> slice:
    """sensordata columns of the four foot contact sensors (found, force xyz), which must be adjacent;
    sensor_slice(name) -> slice is the simulation's lookup."""
    slices = [sensor_slice(f"{leg}_foot_force") for leg in LEG_NAMES]
    adjacent = all(b.start == a.stop for a, b in itertools.pairwise(slices))
    if not adjacent or slices[0].stop - slices[0].start != 4:
        raise ValueError("the foot contact sensors must be adjacent, FR FL RR RL, each 'found force' (4 values)")
    return slice(slices[0].start, slices[-1].stop)
