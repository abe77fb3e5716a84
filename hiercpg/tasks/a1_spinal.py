"""Phase 1 (Section III-A): the spinal policy outputs mu, nu of the four oscillators on flat ground."""

from __future__ import annotations

import torch

from hiercpg.envs import rewards as rew
from hiercpg.envs.config import EnvCfg, ObservationCfg, RewardCfg
from hiercpg.envs.legged_env import LeggedEnv
from hiercpg.envs.observations import (
    ObsTerm,
    base_ang_vel,
    base_lin_vel,
    cpg_amplitude,
    cpg_amplitude_rate,
    cpg_phase,
    cpg_phase_rate,
    foot_contact,
    joint_pos,
    joint_vel,
    projected_gravity,
    spinal_action,
    velocity_command,
)
from hiercpg.rl.config import TrainCfg

ENV_CLASS = LeggedEnv

# The spinal observation of Section III-A-2, in the paper's order.
SPINAL_TERMS: tuple[ObsTerm, ...] = (
    ObsTerm("cpg_r", cpg_amplitude, group="cpg"),
    ObsTerm("cpg_r_dot", cpg_amplitude_rate, scale=1.0 / 30.0, group="cpg"),
    ObsTerm("cpg_theta", cpg_phase, scale=1.0 / torch.pi, group="cpg"),
    ObsTerm("cpg_theta_dot", cpg_phase_rate, scale=1.0 / 30.0, group="cpg"),
    ObsTerm("last_action", spinal_action, group="action"),
    ObsTerm("command", velocity_command, scale=2.0, group="command"),
    ObsTerm("foot_contact", foot_contact, group="contacts"),
    ObsTerm("projected_gravity", projected_gravity, noise=0.05, group="imu"),
    ObsTerm("base_lin_vel", base_lin_vel, scale=2.0, noise=0.1, group="imu"),
    ObsTerm("base_ang_vel", base_ang_vel, scale=0.25, noise=0.2, group="imu"),
    ObsTerm("joint_pos", joint_pos, noise=0.01, group="joints"),
    ObsTerm("joint_vel", joint_vel, scale=0.05, noise=1.5, group="joints"),
)


SPINAL_REWARDS: tuple[rew.RewardTerm, ...] = (
    rew.RewardTerm("linear_velocity", rew.linear_velocity, 10.0),
    rew.RewardTerm("orientation", rew.orientation, 20.0),
    rew.RewardTerm("orientation_yaw", rew.orientation_yaw, 30.0),
    rew.RewardTerm("power", rew.power, 0.01),
    rew.RewardTerm("locomotion_distance", rew.locomotion_distance, 800.0),
    rew.RewardTerm("feet_contact_forces", rew.feet_contact_forces, 0.1),
)
"""Table I, phase 1 (weights in units of dt)."""


def env_cfg() -> EnvCfg:
    """Flat ground, commands vx in [0.5, 2.0] m/s, the spinal observation and the rewards of Table I (phase 1)."""
    return EnvCfg(observations=ObservationCfg(terms=SPINAL_TERMS), rewards=RewardCfg(terms=SPINAL_REWARDS))


def train_cfg() -> TrainCfg:
    """legged_gym's PPO with the paper's [512, 256, 128] networks."""
    return TrainCfg(experiment_name="a1_spinal", max_iterations=1000)
