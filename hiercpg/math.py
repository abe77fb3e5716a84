"""Batched quaternion helpers. One convention throughout: MuJoCo's (w, x, y, z)."""

from __future__ import annotations

import torch


def quat_rotate(quat_wxyz: torch.Tensor, vec: torch.Tensor) -> torch.Tensor:
    """Rotate vectors (..., 3) by unit quaternions (..., 4): body frame -> world frame."""
    w = quat_wxyz[..., :1]
    xyz = quat_wxyz[..., 1:]
    t = 2.0 * torch.cross(xyz, vec, dim=-1)
    return vec + w * t + torch.cross(xyz, t, dim=-1)


def quat_rotate_inverse(quat_wxyz: torch.Tensor, vec: torch.Tensor) -> torch.Tensor:
    """Rotate vectors (..., 3) by the inverse of unit quaternions (..., 4): world frame -> body frame."""
    conj = torch.cat([quat_wxyz[..., :1], -quat_wxyz[..., 1:]], dim=-1)
    return quat_rotate(conj, vec)


def quat_to_euler(quat_wxyz: torch.Tensor) -> torch.Tensor:
    """Roll, pitch, yaw (..., 3) [rad] of unit quaternions (ZYX intrinsic convention)."""
    w, x, y, z = quat_wxyz.unbind(-1)
    roll = torch.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = torch.asin((2.0 * (w * y - z * x)).clamp(-1.0, 1.0))
    yaw = torch.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return torch.stack([roll, pitch, yaw], dim=-1)


def quat_from_euler(roll: torch.Tensor, pitch: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """Unit quaternions (..., 4) from roll, pitch, yaw [rad] (inverse of quat_to_euler)."""
    cr, sr = torch.cos(roll * 0.5), torch.sin(roll * 0.5)
    cp, sp = torch.cos(pitch * 0.5), torch.sin(pitch * 0.5)
    cy, sy = torch.cos(yaw * 0.5), torch.sin(yaw * 0.5)
    return torch.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        dim=-1,
    )


def yaw_rotate(yaw: torch.Tensor, vec_xy: torch.Tensor) -> torch.Tensor:
    """Rotate planar vectors (N, ..., 2) about z by yaw (N,) [rad]."""
    c = torch.cos(yaw).view(-1, *([1] * (vec_xy.dim() - 2)))
    s = torch.sin(yaw).view(-1, *([1] * (vec_xy.dim() - 2)))
    x, y = vec_xy[..., 0], vec_xy[..., 1]
    return torch.stack([c * x - s * y, s * x + c * y], dim=-1)


def wrap_to_pi(angle: torch.Tensor) -> torch.Tensor:
    """Wrap angles to [-pi, pi)."""
    return torch.remainder(angle + torch.pi, 2.0 * torch.pi) - torch.pi
