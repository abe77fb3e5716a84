"""Inverse kinematics against MuJoCo's forward kinematics of resources/a1/a1.xml."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import torch

from hiercpg import A1_XML
from hiercpg.cpg import LEG_NAMES, CpgCfg, LegGeometry, cpg_params, inverse_kinematics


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
    params = cpg_params(CpgCfg(), 0.001)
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
    params = cpg_params(CpgCfg(), 0.001)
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


def test_ik_never_leaves_the_joint_ranges_and_projects_unreachable_targets() -> None:
    params = cpg_params(CpgCfg(), 0.001)
    legs = LegGeometry()
    model = mujoco.MjModel.from_xml_path(str(A1_XML))
    for part, bounds in (("hip", legs.hip_range), ("thigh", legs.thigh_range), ("calf", legs.calf_range)):
        assert np.allclose(model.joint(f"FR_{part}_joint").range, bounds, atol=1e-5), part
    # Targets all over a box around the hip, far outside the workspace included.
    feet = torch.empty(2000, 4, 3).uniform_(-0.5, 0.5)
    joints = inverse_kinematics(feet, params)
    for j, (low, high) in enumerate((legs.hip_range, legs.thigh_range, legs.calf_range)):
        assert joints[..., j].min() >= low - 1e-6 and joints[..., j].max() <= high + 1e-6
    # A target straight below the hip beyond reach lands at full reach (knee at its limit), same direction.
    reach = 2 * 0.2 * math.cos(-legs.calf_range[1] / 2)
    far = torch.tensor([[[0.0, -params.hip_offset, -0.5], [0.0, params.hip_offset, -0.5]] * 2])
    data = mujoco.MjData(model)
    data.qpos[3:7] = [1, 0, 0, 0]
    data.qpos[7:] = inverse_kinematics(far, params).reshape(12).numpy()
    mujoco.mj_kinematics(model, data)
    feet_fk = hip_frame_feet(model, data)
    assert np.allclose(feet_fk[:, 2], -reach, atol=1e-4) and np.abs(feet_fk[:, 0]).max() < 1e-4


def test_how_high_the_offsets_lift_the_swing_foot() -> None:
    """Why a1_descending's z_off reaches +0.25 m: at the swing apex (0.07 m + z_off above the stance plane at the
    nominal 0.30 m hip height) +0.20 m lifts the foot 0.27 m, short of a 0.30 m box top plus the foot's 0.02 m
    radius, +0.25 m lifts it 0.32 m with the foot ahead of (or behind) the hip, and a larger bound gains nothing:
    past the folded leg's reach the IK's projection gives height back."""
    model = mujoco.MjModel.from_xml_path(str(A1_XML))
    data = mujoco.MjData(model)
    cfg = CpgCfg()
    params = cpg_params(cfg, 0.001)

    def lift(z_off: float, x_off: float) -> float:
        apex = -cfg.body_height + cfg.ground_clearance + z_off
        target = torch.tensor([[[x_off, side * params.hip_offset, apex] for side in (-1.0, 1.0, -1.0, 1.0)]])
        data.qpos[7:] = inverse_kinematics(target, params).reshape(12).numpy()
        data.qpos[3:7] = [1, 0, 0, 0]
        mujoco.mj_kinematics(model, data)
        return float(hip_frame_feet(model, data)[0, 2]) + cfg.body_height

    assert abs(lift(0.20, 0.12) - 0.27) < 0.005 and abs(lift(0.20, -0.12) - 0.27) < 0.005
    assert lift(0.25, 0.12) > 0.315 and lift(0.25, -0.12) > 0.315
    assert max(lift(0.40, x) for x in (-0.12, 0.0, 0.12)) < lift(0.25, 0.12)
