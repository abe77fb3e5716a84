"""Reward terms of the paper's Table I, each a pure function of a RobotState.

Tasks list the terms they use explicitly as RewardTerm(name, function, weight); weights are given in
units of the policy dt ("10 dt" is weight 10) and the env multiplies them by dt once, at construction.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import torch

from hiercpg.envs.state import RobotState


@dataclass(frozen=True)
class RewardParams:
    """Constants shared by the reward terms."""

    tracking_sigma: float = 0.25
    """sigma of the squared exponential phi(x) = exp(-|x|^2 / sigma)."""
    max_contact_force: float = 180.0
    """F_max [N] of the feet-contact-force penalty."""
    stumble_ratio: float = 5.0
    """A foot stumbles when |F_xy| > ratio * |F_z|."""
    vertical_surface_ratio: float = 1.0
    """A foot touches a vertical surface when |F_xy| > ratio * |F_z| (the force is mostly horizontal)."""


RewardFn = Callable[[RobotState, RewardParams], torch.Tensor]


@dataclass(frozen=True)
class RewardTerm:
    """One reward term: its log name, function and weight (in units of dt)."""

    name: str
    function: RewardFn
    weight: float


def linear_velocity(s: RobotState, p: RewardParams) -> torch.Tensor:
    """phi(v_cmd,xy - v_b,xy): tracking of the commanded planar velocity."""
    error = torch.sum(torch.square(s.commands[:, :2] - s.base_lin_vel_b[:, :2]), dim=1)
    return torch.exp(-error / p.tracking_sigma)


def orientation(s: RobotState, p: RewardParams) -> torch.Tensor:
    """-(roll^2 + pitch^2)."""
    return -torch.sum(torch.square(s.base_euler[:, :2]), dim=1)


def orientation_yaw(s: RobotState, p: RewardParams) -> torch.Tensor:
    """-(heading error)^2, the heading target being the yaw at the episode's start."""
    return -torch.square(s.base_euler[:, 2])


def power(s: RobotState, p: RewardParams) -> torch.Tensor:
    """-sum_j |tau_j * qdot_j| (mean over the substeps of the policy step)."""
    return -s.power


def locomotion_distance(s: RobotState, p: RewardParams) -> torch.Tensor:
    """min(progress along the commanded direction, |v_cmd| dt) [m]."""
    cmd_xy = s.commands[:, :2]
    speed = torch.linalg.vector_norm(cmd_xy, dim=1)
    direction = cmd_xy / speed.clamp(min=1e-6).unsqueeze(1)
    progress = torch.sum(s.base_displacement_b[:, :2] * direction, dim=1)
    return torch.minimum(progress, speed * s.dt)


def feet_contact_forces(s: RobotState, p: RewardParams) -> torch.Tensor:
    """-sum_i max(|F_i| - F_max, 0) [N]."""
    excess = torch.linalg.vector_norm(s.foot_forces_w, dim=2) - p.max_contact_force
    return -torch.sum(excess.clamp(min=0.0), dim=1)


def _horizontal_over_vertical(s: RobotState, ratio: float | torch.Tensor) -> torch.Tensor:
    forces = s.foot_forces_w
    return torch.linalg.vector_norm(forces[..., :2], dim=2) > ratio * forces[..., 2].abs()


def feet_stumble(s: RobotState, p: RewardParams) -> torch.Tensor:
    """-any_i(|F_xy,i| > 5 |F_z,i|): a foot pushed sideways into an edge or riser."""
    return -_horizontal_over_vertical(s, p.stumble_ratio).any(dim=1).float()


def descending_action(s: RobotState, p: RewardParams) -> torch.Tensor:
    """-|a_desc|^2."""
    return -torch.sum(torch.square(s.descending_action), dim=1)


def feet_vertical_surface(s: RobotState, p: RewardParams) -> torch.Tensor:
    """-(number of feet in contact whose contact force is mostly horizontal, i.e. touching a riser or wall)."""
    touching = _horizontal_over_vertical(s, p.vertical_surface_ratio) & s.foot_contact
    return -touching.sum(dim=1).float()


class RewardTable:
    """A task's reward terms at run time: weights times dt, each step's total, per-episode sums for the log."""

    def __init__(
        self,
        terms: tuple[RewardTerm, ...],
        params: RewardParams,
        only_positive: bool,
        dt: float,
        num_envs: int,
        device: str,
    ) -> None:
        self.terms = [(t.name, t.function, t.weight * dt) for t in terms if t.weight != 0.0]
        """(name, function, weight x dt) of every term with a weight."""
        self.only_positive = only_positive
        # The terms read the parameters from one device tensor (as 0-d views), so new values (a training stage's)
        # are copied in place: a captured or compiled step sees them without being rebuilt.
        self._param_names = [field.name for field in dataclasses.fields(params)]
        self._param_values = torch.tensor([getattr(params, name) for name in self._param_names], device=device)
        views = dict(zip(self._param_names, self._param_values.unbind(), strict=True))
        self._param_views = type(params)(**views)
        self._params = params
        self.names = [name for name, _, _ in self.terms]
        self._weights = torch.tensor([weight for _, _, weight in self.terms], device=device).unsqueeze(1)
        self._sums = torch.zeros(len(self.terms), num_envs, device=device)
        """(terms, N) each term's weighted sum over the running episode (one tensor: a few ops per step)."""

    @property
    def params(self) -> RewardParams:
        """The reward parameters the terms use now."""
        return self._params

    @params.setter
    def params(self, params: RewardParams) -> None:
        values = [getattr(params, name) for name in self._param_names]
        self._param_values.copy_(torch.tensor(values, dtype=self._param_values.dtype))
        self._params = params

    @property
    def episode_sums(self) -> dict[str, torch.Tensor]:
        """Each term's weighted sum over the running episode, (N,) views by name."""
        return dict(zip(self.names, self._sums.unbind(), strict=True))

    def compute(self, state: RobotState) -> torch.Tensor:
        """(N,) this step's reward; each term also adds into its episode sum."""
        if not self.terms:
            return torch.zeros(state.base_pos_w.shape[0], device=state.base_pos_w.device)
        values = torch.stack([function(state, self._param_views) for _, function, _ in self.terms]) * self._weights
        self._sums += values
        total = values.sum(dim=0)
        return total.clamp(min=0.0) if self.only_positive else total

    def finish_episodes(self, done: torch.Tensor, episode_length_s: float) -> dict[str, torch.Tensor]:
        """Mean per-second return of each term over the episodes ending now (done (N,) float); zeroes their sums."""
        count = done.sum().clamp(min=1.0)
        means = (self._sums * done).sum(dim=1) / count / episode_length_s
        self._sums.mul_(1.0 - done)
        return {f"Episode_Reward/{name}": mean for name, mean in zip(self.names, means.unbind(), strict=True)}
