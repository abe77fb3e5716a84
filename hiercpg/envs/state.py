"""A snapshot of everything the MDP terms read, refreshed once per policy step.

Reward and observation terms are pure functions of a RobotState, so tests can hand-build one.
Frame suffixes: _w world, _b body (trunk). Shapes are (num_envs, ...).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from hiercpg.cpg.actuation import CentralPatternGenerator
from hiercpg.envs.kernels import trunk_state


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
    """(N, P) terrain height below the trunk at the scan points [m]; P = 0 without a scanner. Scanned once
    per step, for the observation: the state the rewards and terminations see holds an empty (N, 0) map."""
    dt: float
    """Policy step [s]."""


def make_robot_state(
    qpos: torch.Tensor,
    qvel: torch.Tensor,
    *,
    foot_forces_w: torch.Tensor,
    trunk_contact: torch.Tensor,
    cpg: CentralPatternGenerator,
    commands: torch.Tensor,
    spinal_action: torch.Tensor,
    descending_action: torch.Tensor,
    heading_target: torch.Tensor,
    last_base_pos_w: torch.Tensor,
    default_joint_pos: torch.Tensor,
    height_map: torch.Tensor,
    contact_threshold: float,
    dt: float,
) -> RobotState:
    """The RobotState of robots with a free base: qpos (N, 19) = pos, quat wxyz, 12 joints; qvel (N, 18) =
    linear velocity (world), angular velocity (body), 12 joints; the rest as in RobotState."""
    trunk = trunk_state(qpos, qvel, heading_target, last_base_pos_w)  # one kernel (hiercpg.envs.kernels)
    return RobotState(
        base_pos_w=qpos[:, 0:3],
        base_quat_w=qpos[:, 3:7],
        base_lin_vel_b=trunk[:, 0:3],
        base_ang_vel_b=qvel[:, 3:6],
        projected_gravity_b=trunk[:, 3:6],
        base_euler=trunk[:, 6:9],
        base_displacement_b=trunk[:, 9:12],
        joint_pos=qpos[:, 7:],
        joint_vel=qvel[:, 6:],
        default_joint_pos=default_joint_pos,
        foot_forces_w=foot_forces_w,
        foot_contact=torch.linalg.vector_norm(foot_forces_w, dim=2) > contact_threshold,
        trunk_contact=trunk_contact,
        power=cpg.power.sum(dim=1),
        commands=commands,
        cpg_r=cpg.r,
        cpg_r_dot=cpg.r_dot,
        cpg_theta=cpg.theta,
        cpg_theta_dot=cpg.nu,
        spinal_action=spinal_action,
        descending_action=descending_action,
        height_map=height_map,
        dt=dt,
    )
