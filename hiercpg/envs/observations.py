"""Observation terms: each a pure function of a RobotState with its scale and noise.

Tasks list the terms in order; the env derives the observation size and the noise vector from the
same list, so nothing is counted by hand.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import torch

from hiercpg.envs.state import RobotState

ObsFn = Callable[[RobotState], torch.Tensor]


@dataclass(frozen=True)
class ObsTerm:
    """One observation term: name, function, scale and uniform noise amplitude (before scaling)."""

    name: str
    function: ObsFn
    scale: float = 1.0
    noise: float = 0.0
    group: str = "proprio"
    """Sensor group ("imu", "joints", "cpg", "command", "contacts", "vision", ...), used by delay experiments."""


def cpg_amplitude(s: RobotState) -> torch.Tensor:
    return s.cpg_r


def cpg_amplitude_rate(s: RobotState) -> torch.Tensor:
    return s.cpg_r_dot


def cpg_phase(s: RobotState) -> torch.Tensor:
    return s.cpg_theta


def cpg_phase_rate(s: RobotState) -> torch.Tensor:
    return s.cpg_theta_dot


def spinal_action(s: RobotState) -> torch.Tensor:
    return s.spinal_action


def velocity_command(s: RobotState) -> torch.Tensor:
    return s.commands


def foot_contact(s: RobotState) -> torch.Tensor:
    return s.foot_contact.float()


def foot_force_ratio(s: RobotState) -> torch.Tensor:
    """Per foot |F_xy| / (|F_z| + 10 N), clipped to 3: near 0 in the air, below the friction coefficient on
    ground it stands on, large against a riser or wall (what the contact bools cannot tell apart)."""
    forces = s.foot_forces_w
    horizontal = torch.linalg.vector_norm(forces[..., :2], dim=2)
    return (horizontal / (forces[..., 2].abs() + 10.0)).clamp(max=3.0)


def projected_gravity(s: RobotState) -> torch.Tensor:
    return s.projected_gravity_b


def base_lin_vel(s: RobotState) -> torch.Tensor:
    return s.base_lin_vel_b


def base_ang_vel(s: RobotState) -> torch.Tensor:
    return s.base_ang_vel_b


def heading_error(s: RobotState) -> torch.Tensor:
    """Yaw minus the episode's target heading [rad]: what the yaw penalty reads, made visible to the policy."""
    return s.base_euler[:, 2:3]


def joint_pos(s: RobotState) -> torch.Tensor:
    return s.joint_pos - s.default_joint_pos


def joint_vel(s: RobotState) -> torch.Tensor:
    return s.joint_vel


def base_height_over_map(s: RobotState) -> torch.Tensor:
    """legged_gym's height scan: trunk height - 0.5 - terrain height, clipped to [-1, 1]."""
    return (s.base_pos_w[:, 2:3] - 0.5 - s.height_map).clamp(-1.0, 1.0)


class ObservationLayout:
    """Sizes, slices and noise vector of an ordered term list, derived by evaluating the terms once."""

    def __init__(self, terms: Sequence[ObsTerm], state: RobotState) -> None:
        self.terms = tuple(terms)
        self.slices: dict[str, slice] = {}
        noise, scale = [], []
        start = 0
        for term in self.terms:
            width = term.function(state).shape[1]
            self.slices[term.name] = slice(start, start + width)
            noise.append(torch.full((width,), term.noise * term.scale))
            scale.append(torch.full((width,), term.scale))
            start += width
        self.size = start
        device = state.base_pos_w.device
        self.noise_vec = torch.cat(noise).to(device)
        self._scale_vec = torch.cat(scale).to(device)  # one multiply for all terms

    def compute(self, state: RobotState) -> torch.Tensor:
        """(N, size) scaled, noise-free observation."""
        return torch.cat([term.function(state) for term in self.terms], dim=1) * self._scale_vec

    def group_mask(self, groups: Sequence[str]) -> torch.Tensor:
        """(size,) bool: the columns of the terms of these sensor groups."""
        mask = torch.zeros(self.size, dtype=torch.bool, device=self.noise_vec.device)
        mask[[c for group in groups for c in self.group_columns(group)]] = True
        return mask

    def group_columns(self, group: str) -> list[int]:
        """Columns belonging to terms of a sensor group."""
        return [c for t in self.terms if t.group == group for c in range(*self.slices[t.name].indices(self.size))]
