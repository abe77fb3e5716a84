"""The env's fixed per-step arithmetic as warp kernels (torch custom ops, hiercpg.sim.torch_ops).

- `trunk_state`: the trunk's part of the RobotState refresh (body-frame velocity, projected gravity, Euler
  angles, heading-frame displacement), ~90 small torch ops, and the state is refreshed twice per step.
- `reset_pose`: the randomised start pose of the envs being reset, written in place (~70 ops in torch).

Each has a `*_reference` in plain torch beside it: the definition the kernel is tested against.
Reward and observation terms stay plain torch functions (the part researchers edit).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
import warp as wp

from hiercpg.math import quat_from_euler, quat_rotate_inverse, quat_to_euler, wrap_to_pi, yaw_rotate
from hiercpg.sim.torch_ops import launch

# Forward-only kernels (nothing differentiates through them): no adjoint code, about half the compile.
wp.set_module_options({"enable_backward": False})

if TYPE_CHECKING:  # the configs import the state module, which imports this one
    from hiercpg.envs.config import InitStateCfg

TRUNK_COLUMNS = 12
"""base_lin_vel_b (3), projected_gravity_b (3), base_euler (3), base_displacement_b (3)."""


@wp.kernel
def _trunk_state_kernel(
    qpos: wp.array2d(dtype=float),
    qvel: wp.array2d(dtype=float),
    heading_target: wp.array(dtype=float),
    last_base_pos_w: wp.array2d(dtype=float),
    out: wp.array2d(dtype=float),
):
    i = wp.tid()
    w, x, y, z = qpos[i, 3], qpos[i, 4], qpos[i, 5], qpos[i, 6]
    q = wp.quat(x, y, z, w)  # warp's quaternions are xyzw; MuJoCo's (and ours) wxyz
    lin_b = wp.quat_rotate_inv(q, wp.vec3(qvel[i, 0], qvel[i, 1], qvel[i, 2]))
    gravity_b = wp.quat_rotate_inv(q, wp.vec3(0.0, 0.0, -1.0))
    roll = wp.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = wp.asin(wp.clamp(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = wp.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    heading = yaw - heading_target[i] + wp.pi
    heading = heading - 2.0 * wp.pi * wp.floor(heading / (2.0 * wp.pi)) - wp.pi  # wrapped to [-pi, pi)
    dx = qpos[i, 0] - last_base_pos_w[i, 0]
    dy = qpos[i, 1] - last_base_pos_w[i, 1]
    c, s = wp.cos(yaw), wp.sin(yaw)
    for k in range(3):
        out[i, k] = lin_b[k]
        out[i, 3 + k] = gravity_b[k]
    out[i, 6] = roll
    out[i, 7] = pitch
    out[i, 8] = heading
    out[i, 9] = c * dx + s * dy  # rotated by -yaw: the heading frame
    out[i, 10] = -s * dx + c * dy
    out[i, 11] = qpos[i, 2] - last_base_pos_w[i, 2]


@torch.library.custom_op("hiercpg::trunk_state", mutates_args=())
def trunk_state(
    qpos: torch.Tensor, qvel: torch.Tensor, heading_target: torch.Tensor, last_base_pos_w: torch.Tensor
) -> torch.Tensor:
    """(N, 12): base_lin_vel_b, projected_gravity_b, base_euler (roll, pitch, heading error), base_displacement_b
    of free-base robots: qpos (N, >= 7) = pos, quat wxyz, ...; qvel (N, >= 3) = world linear velocity, ..."""
    out = torch.empty(qpos.shape[0], TRUNK_COLUMNS, dtype=torch.float32, device=qpos.device)
    inputs = [t.float().contiguous() for t in (qpos, qvel, heading_target, last_base_pos_w)]
    launch(_trunk_state_kernel, (qpos.shape[0],), [*inputs, out], qpos.device)
    return out


@trunk_state.register_fake
def _(qpos: torch.Tensor, qvel: torch.Tensor, heading_target: torch.Tensor, last_base_pos_w: torch.Tensor):
    return qpos.new_empty(qpos.shape[0], TRUNK_COLUMNS)


def trunk_state_reference(
    qpos: torch.Tensor, qvel: torch.Tensor, heading_target: torch.Tensor, last_base_pos_w: torch.Tensor
) -> torch.Tensor:
    """trunk_state in plain torch."""
    quat = qpos[:, 3:7]
    euler = quat_to_euler(quat)
    yaw = euler[:, 2].clone()
    euler[:, 2] = wrap_to_pi(yaw - heading_target)
    displacement = qpos[:, 0:3] - last_base_pos_w
    displacement_b = torch.cat([yaw_rotate(-yaw, displacement[:, :2]), displacement[:, 2:]], dim=1)
    gravity_w = torch.zeros_like(displacement)
    gravity_w[:, 2] = -1.0
    lin_vel_b = quat_rotate_inverse(quat, qvel[:, 0:3])
    return torch.cat([lin_vel_b, quat_rotate_inverse(quat, gravity_w), euler, displacement_b], dim=1)


RESET_NOISE_COLUMNS = 23
"""x, y, yaw, roll, pitch, 12 joint angles, linear velocity (3), angular velocity (3): uniform noise, scaled."""


def reset_noise_scale(init: InitStateCfg, device: str) -> torch.Tensor:
    """(RESET_NOISE_COLUMNS,) half-widths of the reset noise, in the column order the kernel reads."""
    widths = (
        [init.xy_range] * 2 + [init.yaw_range] + [init.roll_pitch_range] * 2 + [init.joint_pos_range] * 12
        + [init.base_lin_vel_range] * 3 + [init.base_ang_vel_range] * 3
    )  # fmt: skip
    return torch.tensor(widths, device=device)


@wp.kernel
def _reset_pose_kernel(
    mask: wp.array(dtype=wp.bool),
    noise: wp.array2d(dtype=float),
    xy: wp.array2d(dtype=float),
    ground_z: wp.array(dtype=float),
    default_joint_pos: wp.array(dtype=float),
    base_height: float,
    qpos: wp.array2d(dtype=float),
    qvel: wp.array2d(dtype=float),
    heading_target: wp.array(dtype=float),
    last_base_pos_w: wp.array2d(dtype=float),
):
    i = wp.tid()
    if not mask[i]:
        return
    z = ground_z[i] + base_height
    yaw, roll, pitch = noise[i, 2], noise[i, 3], noise[i, 4]
    cr, sr = wp.cos(0.5 * roll), wp.sin(0.5 * roll)
    cp, sp = wp.cos(0.5 * pitch), wp.sin(0.5 * pitch)
    cy, sy = wp.cos(0.5 * yaw), wp.sin(0.5 * yaw)
    qpos[i, 0] = xy[i, 0]
    qpos[i, 1] = xy[i, 1]
    qpos[i, 2] = z
    qpos[i, 3] = cr * cp * cy + sr * sp * sy  # wxyz, ZYX Euler angles (hiercpg.math.quat_from_euler)
    qpos[i, 4] = sr * cp * cy - cr * sp * sy
    qpos[i, 5] = cr * sp * cy + sr * cp * sy
    qpos[i, 6] = cr * cp * sy - sr * sp * cy
    for j in range(12):
        qpos[i, 7 + j] = default_joint_pos[j] + noise[i, 5 + j]
        qvel[i, 6 + j] = 0.0
    for k in range(6):
        qvel[i, k] = noise[i, 17 + k]
    heading_target[i] = yaw
    last_base_pos_w[i, 0] = xy[i, 0]
    last_base_pos_w[i, 1] = xy[i, 1]
    last_base_pos_w[i, 2] = z


@torch.library.custom_op("hiercpg::reset_pose", mutates_args=("qpos", "qvel", "heading_target", "last_base_pos_w"))
def reset_pose(
    mask: torch.Tensor,
    noise: torch.Tensor,
    xy: torch.Tensor,
    ground_z: torch.Tensor,
    default_joint_pos: torch.Tensor,
    base_height: float,
    qpos: torch.Tensor,
    qvel: torch.Tensor,
    heading_target: torch.Tensor,
    last_base_pos_w: torch.Tensor,
) -> None:
    """For the envs in mask (N,): trunk at xy (N, 2) `base_height` above ground_z (N,), orientation from the
    noise's roll, pitch and yaw, joints at default + noise, velocities from the noise (joints at rest); the
    yaw becomes the heading target and the pose the last trunk position. noise: (N, RESET_NOISE_COLUMNS)."""
    inputs = [mask, noise.contiguous(), xy.contiguous(), ground_z.contiguous(), default_joint_pos, base_height]
    launch(_reset_pose_kernel, (mask.shape[0],), [*inputs, qpos, qvel, heading_target, last_base_pos_w], mask.device)


def reset_pose_reference(
    mask: torch.Tensor,
    noise: torch.Tensor,
    xy: torch.Tensor,
    ground_z: torch.Tensor,
    default_joint_pos: torch.Tensor,
    base_height: float,
    qpos: torch.Tensor,
    qvel: torch.Tensor,
    heading_target: torch.Tensor,
    last_base_pos_w: torch.Tensor,
) -> None:
    """reset_pose in plain torch."""
    yaw = noise[:, 2]
    quat = quat_from_euler(noise[:, 3], noise[:, 4], yaw)
    pose = torch.cat([xy, (ground_z + base_height).unsqueeze(1), quat, default_joint_pos + noise[:, 5:17]], dim=1)
    velocity = torch.cat([noise[:, 17:23], torch.zeros_like(noise[:, 5:17])], dim=1)
    column = mask.unsqueeze(1)
    qpos[:] = torch.where(column, pose, qpos)
    qvel[:] = torch.where(column, velocity, qvel)
    heading_target[:] = torch.where(mask, yaw, heading_target)
    last_base_pos_w[:] = torch.where(column, pose[:, 0:3], last_base_pos_w)
