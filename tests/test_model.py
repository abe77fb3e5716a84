"""resources/a1/a1.xml against the robot's facts, and standing under the 1 kHz PD loop."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import torch

from hiercpg import A1_XML
from hiercpg.cpg import JOINT_NAMES, LEG_NAMES
from hiercpg.envs.legged_env import LeggedEnv
from tests.conftest import small_cfg


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(A1_XML))


def test_mass_and_names(model: mujoco.MjModel) -> None:
    assert abs(model.body_mass.sum() - 12.45) < 0.1
    assert tuple(model.joint(i).name for i in range(1, model.njnt)) == JOINT_NAMES
    for leg in LEG_NAMES:
        assert model.geom(f"{leg}_foot").type == mujoco.mjtGeom.mjGEOM_SPHERE
        assert model.geom(f"{leg}_foot").size[0] == pytest.approx(0.02)
    assert model.site("imu").id >= 0


def test_link_lengths(model: mujoco.MjModel) -> None:
    for leg in LEG_NAMES:
        side = 1.0 if leg[1] == "L" else -1.0
        front = 1.0 if leg[0] == "F" else -1.0
        assert np.allclose(model.body(f"{leg}_hip").pos, [front * 0.183, side * 0.047, 0.0])
        assert np.allclose(model.body(f"{leg}_thigh").pos, [0.0, side * 0.08505, 0.0])
        assert np.allclose(model.body(f"{leg}_calf").pos, [0.0, 0.0, -0.2])
        assert np.allclose(model.geom(f"{leg}_foot").pos, [0.0, 0.0, -0.2])


def test_joint_ranges_and_torque_limits(model: mujoco.MjModel) -> None:
    expected = {"hip": (-0.802851, 0.802851), "thigh": (-1.0472, 4.18879), "calf": (-2.69653, -0.916298)}
    for name in JOINT_NAMES:
        part = name.split("_")[1]
        assert np.allclose(model.joint(name).range, expected[part])
    assert np.allclose(model.actuator_ctrlrange, [[-33.5, 33.5]] * 12)
    # Only primitive colliders: no meshes, no cylinders (MuJoCo Warp's analytic pairs).
    allowed = {mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_SPHERE}
    assert all(mujoco.mjtGeom(t) in allowed for t in model.geom_type)


def test_nominal_pose_stands_for_two_seconds(cpu_device: str) -> None:
    env = LeggedEnv(small_cfg(2), cpu_device)
    stand = torch.full((2, 8), -4.0)  # x 0.25 -> -1: mu = 1 (zero step length), nu = 0 (phase frozen)
    heights = []
    for _ in range(200):  # 200 policy steps = 2 s of 1 kHz PD
        _, _, dones, _ = env.step(stand)
        assert not dones.any()
        heights.append(env.state.base_pos_w[:, 2].clone())
    heights = torch.stack(heights)
    assert heights[-50:].std() < 1e-3
    assert 0.28 < heights[-1].min() < 0.34
    assert env.state.base_euler[:, :2].abs().max() < math.radians(3)
    # Standing still: the four feet carry the robot's weight.
    weight = env.sim.mj_model.body_mass.sum() * 9.81
    assert torch.allclose(env.state.foot_forces_w[..., 2].sum(dim=1), torch.full((2,), weight), rtol=0.03)
    assert env.state.foot_contact.all()
