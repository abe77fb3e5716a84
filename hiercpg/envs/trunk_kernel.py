"""The trunk's part of the RobotState refresh as one warp kernel (a torch custom op, hiercpg.sim.torch_ops).

In plain torch, body-frame velocity, projected gravity, the Euler angles and the heading-frame displacement
are ~90 small ops, and the state is refreshed twice per step (after the physics and after the resets).
`trunk_state_reference` is the same computation in torch, the definition the kernel is tested against.
"""

from __future__ import annotations

import torch
import warp as wp

from hiercpg.math import quat_rotate_inverse, quat_to_euler, wrap_to_pi, yaw_rotate
from hiercpg.sim.torch_ops import launch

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
