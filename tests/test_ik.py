"""Inverse kinematics against MuJoCo's forward kinematics of resources/a1/a1.xml."""

from __future__ import annotations

import mujoco
import numpy as np
import torch

from hiercpg import A1_XML
from hiercpg.cpg import LEG_NAMES, CentralPatternGenerator, CpgCfg, PdGains, inverse_kinematics


def hip_frame_feet(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Foot site positions relative to each hip (abduction) joint, in the trunk frame: (4, 3)."""
    trunk = model.body("trunk").id
    rot = data.xmat[trunk].reshape(3, 3)
    feet = []
    for leg in LEG_NAMES:
        hip_pos = data.xpos[model.body(f"{leg}_hip").id]
        feet.append(rot.T @ (data.site(f"{leg}_foot").xpos - hip_pos))
    return np.array(feet)


def test_ik_inverts_mujoco_forward_kinematics() -> None:
    model = mujoco.MjModel.from_xml_path(str(A1_XML))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    params = CentralPatternGenerator(1, CpgCfg(), PdGains(), 0.001, 10, "cpu").params
    samples, truth = [], []
    while len(samples) < 200:
        q = np.concatenate([rng.uniform(-0.6, 0.6, 1), rng.uniform(-0.5, 1.6, 1), rng.uniform(-2.6, -0.95, 1)])
        data.qpos[7:] = np.tile(q, 4)
        data.qpos[3:7] = [1, 0, 0, 0]
        mujoco.mj_kinematics(model, data)
        feet = hip_frame_feet(model, data)
        # The analytic IK covers the workspace below the hip (the branch a walking leg uses).
        if np.all(feet[:, 2] < -0.1):
            samples.append(feet)
            truth.append(np.tile(q, 4).reshape(4, 3))
    joints = inverse_kinematics(torch.tensor(np.array(samples), dtype=torch.float32), params)
    err = np.abs(joints.numpy() - np.array(truth)).max()
    assert err < 2e-4, f"IK error {err} rad"


def test_nominal_stance_puts_feet_under_hips() -> None:
    model = mujoco.MjModel.from_xml_path(str(A1_XML))
    data = mujoco.MjData(model)
    params = CentralPatternGenerator(1, CpgCfg(), PdGains(), 0.001, 10, "cpu").params
    targets = torch.tensor(
        [
            [
                [0.05, -params.hip_offset, -0.28],
                [0.0, params.hip_offset, -0.3],
                [-0.1, -params.hip_offset, -0.25],
                [0.08, params.hip_offset + 0.02, -0.31],
            ]
        ]
    )
    joints = inverse_kinematics(targets, params)
    data.qpos[3:7] = [1, 0, 0, 0]
    data.qpos[7:] = joints.reshape(12).numpy()
    mujoco.mj_kinematics(model, data)
    assert np.abs(hip_frame_feet(model, data) - targets[0].numpy()).max() < 1e-5
