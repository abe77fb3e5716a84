"""Sensorimotor delays: per-env ring buffers of observations, batched (Section IV-C).

A delay of k policy steps hands the policy the value observed k steps ago (k = 0: the current one).
After a reset an env's history is filled with its first observation, so no value leaks across episodes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import torch

if TYPE_CHECKING:
    from hiercpg.envs.observations import ObservationLayout


SENSOR_GROUPS = ("imu", "joints", "vision", "contacts")


@dataclass(frozen=True)
class DelayCfg:
    """Which policy's inputs, which sensor groups, and how many policy steps of delay."""

    steps: int = 0
    """Delay in policy steps (10 ms each at 100 Hz); 0 disables."""
    groups: tuple[str, ...] = ("imu",)
    """Observation term groups to delay: "imu", "joints", "vision", "contacts", ... ("all" = every sensor)."""
    policy: str = "both"
    """"spinal", "descending" or "both": whose inputs are delayed."""
    max_steps: int = 0
    """Training randomisation: if > 0, every episode of every env draws its delay uniformly from 0..max_steps
    policy steps (for these groups and policies), and `steps` is not used."""
    undelayed_share: float = 0.0
    """Training randomisation: the share of episodes with no delay at all; the rest draw from 0..max_steps.
    Keeps the undelayed task in the training mix (a uniform draw gives it 1 episode in max_steps + 1)."""

    def __post_init__(self) -> None:
        if self.steps < 0 or self.max_steps < 0:
            raise ValueError(f"a delay cannot be negative (got steps={self.steps}, max_steps={self.max_steps})")
        if not 0.0 <= self.undelayed_share < 1.0:
            raise ValueError(f"the undelayed share of episodes must be in [0, 1) (got {self.undelayed_share})")
        if self.policy not in ("spinal", "descending", "both"):
            raise ValueError(f"delay policy must be spinal, descending or both (got '{self.policy}')")
        if not self.groups or set(self.groups) - {*SENSOR_GROUPS, "all"}:
            raise ValueError(
                f"delay groups must be among {', '.join(SENSOR_GROUPS)} or all (got {', '.join(self.groups) or 'none'})"
            )


TRAINING_DELAY_GROUPS = ("imu", "joints", "vision")


def randomised_delay(
    max_ms: int,
    policy_dt: float,
    policy: str = "both",
    groups: tuple[str, ...] = TRAINING_DELAY_GROUPS,
    undelayed_share: float = 0.0,
) -> DelayCfg:
    """Delay randomisation for training: the sensor groups of `policy`'s inputs (IMU, joint states and
    height map of both policies by default), delayed by a fresh draw from 0..max_ms in every episode (max_ms
    a multiple of the policy step), except for the undelayed share of episodes."""
    step_ms = round(policy_dt * 1000)
    if max_ms <= 0 or max_ms % step_ms:
        raise ValueError(f"the delay randomisation maximum must be a positive multiple of {step_ms} ms (got {max_ms})")
    return DelayCfg(max_steps=max_ms // step_ms, groups=tuple(groups), policy=policy, undelayed_share=undelayed_share)


class DelayBuffer:
    """(history, N, width) ring buffer; push() once per policy step, then read(k) for a k-step delay.

    The write position lives on the device, so pushes and reads can be captured in a CUDA graph.
    """

    def __init__(self, num_envs: int, width: int, max_delay: int, device: str) -> None:
        self.max_delay = max_delay
        self.history = torch.zeros(max_delay + 1, num_envs, width, device=device)
        self.head = torch.zeros(1, dtype=torch.long, device=device)
        self._env_index = torch.arange(num_envs, device=device)

    def push(self, values: torch.Tensor, reset: torch.Tensor | None = None) -> None:
        """Store this step's values (N, width); envs in `reset` (N,) get their whole history set to them."""
        self.head.add_(1).remainder_(self.history.shape[0])
        self.history.index_copy_(0, self.head, values.unsqueeze(0))
        if reset is not None:
            self.history[:] = torch.where(reset.view(1, -1, 1), values.unsqueeze(0), self.history)

    def read(self, delay: int | torch.Tensor) -> torch.Tensor:
        """The values pushed `delay` steps ago (N, width); delay is one int or one per env (N,)."""
        if isinstance(delay, int):
            if not 0 <= delay <= self.max_delay:
                raise ValueError(f"delay {delay} is outside 0..{self.max_delay}")
            return self.history.index_select(0, (self.head - delay) % self.history.shape[0]).squeeze(0)
        rows = (self.head - delay.clamp(0, self.max_delay)) % self.history.shape[0]
        return self.history[rows, self._env_index]


def delay_columns(layout: ObservationLayout, groups: tuple[str, ...]) -> torch.Tensor:
    """(num_obs,) bool: the observation columns of the given sensor groups ("all" = every sensor)."""
    mask = layout.group_mask(SENSOR_GROUPS if "all" in groups else groups)
    if not mask.any():
        raise ValueError(f"no observation term belongs to the delayed groups {groups}")
    return mask


class ObservationDelays:
    """Per-env delays of chosen observation columns, and whose inputs (spinal, descending) they apply to.

    set() replaces the tensors (callers that captured work reading them must capture again); apply() is
    graph-capturable.
    """

    def __init__(self, num_envs: int, num_obs: int, device: str) -> None:
        self.num_envs, self.num_obs, self.device = num_envs, num_obs, device
        self._restart = torch.ones(num_envs, dtype=torch.bool, device=device)
        self.set(
            torch.zeros(num_envs, dtype=torch.long),
            torch.zeros(num_envs, num_obs, dtype=torch.bool),
            torch.zeros(num_envs, dtype=torch.bool),
            torch.zeros(num_envs, dtype=torch.bool),
        )

    @classmethod
    def from_cfg(cls, cfg: DelayCfg, layout: ObservationLayout, num_envs: int, device: str) -> ObservationDelays:
        """cfg for every env (none by default; with max_steps a fresh draw every episode); experiments change
        them later with set()."""
        delays = cls(num_envs, layout.size, device)
        used = cfg.steps or cfg.max_steps
        columns = delay_columns(layout, cfg.groups) if used else torch.zeros(layout.size, dtype=torch.bool)
        whose = [torch.full((num_envs,), cfg.policy in (p, "both"), device=device) for p in ("spinal", "descending")]
        steps = torch.full((num_envs,), 0 if cfg.max_steps else cfg.steps, device=device)
        delays.set(steps, columns.expand(num_envs, -1), *whose, capacity=cfg.max_steps)
        if cfg.max_steps:
            delays.resample(torch.ones(num_envs, dtype=torch.bool, device=device), cfg.max_steps, cfg.undelayed_share)
        return delays

    def set(
        self,
        steps: torch.Tensor,
        columns: torch.Tensor,
        spinal: torch.Tensor,
        descending: torch.Tensor,
        capacity: int = 0,
    ) -> None:
        """steps (N,) policy steps, columns (N, num_obs) which columns, spinal/descending (N,) whose inputs;
        capacity: the longest delay resample() may draw later. Histories restart from the next observation."""
        max_delay = max(int(steps.max()), capacity)
        self._buffer = DelayBuffer(self.num_envs, self.num_obs, max_delay, self.device) if max_delay else None
        self._steps = steps.to(self.device).long()
        self._columns = columns.to(self.device)
        self._mask = self._columns & (self._steps > 0).unsqueeze(1)
        self.spinal, self.descending = spinal.to(self.device), descending.to(self.device)
        self._restart.fill_(True)

    def resample(self, envs: torch.Tensor, max_steps: int, undelayed_share: float = 0.0) -> None:
        """New delays drawn uniformly from 0..max_steps for the envs where envs (N,) is True (training
        randomisation, at their episode start), none for a share of them; in place, so it can run inside a
        captured graph."""
        drawn = torch.randint(0, max_steps + 1, (self.num_envs,), device=self.device)
        if undelayed_share:
            drawn.masked_fill_(torch.rand(self.num_envs, device=self.device) < undelayed_share, 0)
        self._steps.copy_(torch.where(envs, drawn, self._steps))
        self._mask.copy_(self._columns & (self._steps > 0).unsqueeze(1))

    def apply(self, obs: torch.Tensor, just_reset: torch.Tensor) -> torch.Tensor:
        """obs (N, num_obs) with each env's delayed columns taken from its delay's policy steps ago."""
        if self._buffer is None:
            return obs
        self._buffer.push(obs, reset=just_reset | self._restart)
        self._restart.fill_(False)
        return torch.where(self._mask, self._buffer.read(self._steps), obs)
