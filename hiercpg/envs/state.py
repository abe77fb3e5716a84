"""A snapshot of everything the MDP terms read, refreshed once per policy step.

Reward and observation terms are pure functions of a RobotState, so tests can hand-build one.
Frame suffixes: _w world, _b body (trunk). Shapes are (num_envs, ...).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class RobotState:
    """Per-env state for one policy step (num_envs = N)."""

    base_pos_w: torch.Tensor
    """(N, 3) trunk position [m]."""
    base_quat_w: torch.Tensor
    """(N, 4) trunk orientation, wxyz."""
    base_lin_vel_b: torch.Tensor
    """(N, 3) [m/s]."""
    base_ang_vel_b: torch.Tensor
    """(N, 3) [rad/s]."""
    projected_gravity_b: torch.Tensor
    """(N, 3) unit gravity direction in the trunk frame."""
    base_euler: torch.Tensor
    """(N, 3) roll, pitch and heading error (yaw minus the episode's target heading) [rad]."""
    base_displacement_b: torch.Tensor
    """(N, 3) trunk displacement over the last policy step, in the heading (yaw-only) frame [m]."""
    joint_pos: torch.Tensor
    """(N, 12) FR, FL, RR, RL x (hip, thigh, calf) [rad]."""
    joint_vel: torch.Tensor
    """(N, 12) [rad/s]."""
    default_joint_pos: torch.Tensor
    """(12,) nominal stance joint angles [rad]."""
    foot_forces_w: torch.Tensor
    """(N, 4, 3) net contact force on each foot from the terrain [N]."""
    foot_contact: torch.Tensor
    """(N, 4) bool, |F| > contact threshold."""
    trunk_contact: torch.Tensor
    """(N,) bool, the trunk touches the terrain."""
    power: torch.Tensor
    """(N,) mean sum_j |tau_j * qdot_j| over the policy step's substeps [W]."""
    commands: torch.Tensor
    """(N, 3) vx, vy [m/s] and yaw rate [rad/s], body frame."""
    cpg_r: torch.Tensor
    """(N, 4) oscillator amplitudes."""
    cpg_r_dot: torch.Tensor
    """(N, 4) [1/s]."""
    cpg_theta: torch.Tensor
    """(N, 4) phases in [0, 2 pi)."""
    cpg_theta_dot: torch.Tensor
    """(N, 4) phase velocities nu [rad/s]."""
    spinal_action: torch.Tensor
    """(N, 8) last spinal action (mu, nu), clipped to [-1, 1]."""
    descending_action: torch.Tensor
    """(N, 8) last descending action (x_off, z_off), clipped; zeros in phase 1."""
    height_map: torch.Tensor
    """(N, P) terrain height below the trunk at the scan points [m]; P = 0 without a scanner."""
    dt: float
    """Policy step [s]."""
