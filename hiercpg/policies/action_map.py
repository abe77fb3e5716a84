"""Network output -> action in [-1, 1] -> CPG command, written once.

A policy's raw output is multiplied by its action scale and clipped to [-1, 1] (the "unit" action that
the observation's last_action holds); each block of four columns (one per leg) then maps the unit
action onto its command range through the command of action 0: -1 -> low, 0 -> zero, +1 -> high,
linear on each side. For mu and nu, zero is the middle of the range (a plain linear map, as in
CPG-RL); for the foot offsets it is 0 m, so that a silent policy leaves the spinal trajectory alone
even where the range is asymmetric.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import torch
from torch import nn


@dataclass(frozen=True)
class ActionBlock:
    """Four action columns (legs FR, FL, RR, RL) for one CPG input."""

    name: str
    low: float
    high: float
    zero: float
    """Command at action 0 (low <= zero <= high)."""
    unit: str = ""

    def __post_init__(self) -> None:
        if not self.low <= self.zero <= self.high or self.low == self.high:
            raise ValueError(f"action block '{self.name}' needs low <= zero <= high, low < high ({self})")


def rhythm_blocks(amplitude_range: tuple[float, float], frequency_range_hz: tuple[float, float]) -> tuple:
    """The spinal policy's blocks: mu (4), nu (4) [rad/s], each a linear map onto its range."""
    nu_low, nu_high = (2.0 * math.pi * f for f in frequency_range_hz)
    return (
        ActionBlock("mu", *amplitude_range, zero=sum(amplitude_range) / 2),
        ActionBlock("nu", nu_low, nu_high, zero=(nu_low + nu_high) / 2, unit="rad/s"),
    )


def offset_blocks(x_range: tuple[float, float], z_range: tuple[float, float]) -> tuple:
    """The descending policy's blocks: x_off (4), z_off (4) [m], action 0 = no offset."""
    return (
        ActionBlock("x_off", *x_range, zero=0.0, unit="m"),
        ActionBlock("z_off", *z_range, zero=0.0, unit="m"),
    )


class ActionMap(nn.Module):
    """raw (N, 4 * len(blocks)) -> (commands, unit actions); TorchScript- and ONNX-exportable."""

    def __init__(self, blocks: Sequence[ActionBlock], action_scale: float) -> None:
        super().__init__()
        self.blocks = tuple(blocks)
        self.action_scale = float(action_scale)
        self.size = 4 * len(self.blocks)

        def column(attr: str) -> torch.Tensor:
            values = [getattr(b, attr) for b in self.blocks for _ in range(4)]
            return torch.tensor(values, dtype=torch.float32).reshape(len(values))

        self.register_buffer("low", column("low"))
        self.register_buffer("zero", column("zero"))
        self.register_buffer("high", column("high"))

    def unit(self, raw: torch.Tensor) -> torch.Tensor:
        """Network output -> action in [-1, 1]."""
        return (raw * self.action_scale).clamp(-1.0, 1.0)

    def command(self, unit: torch.Tensor) -> torch.Tensor:
        """Action in [-1, 1] -> CPG command, piecewise linear through `zero`."""
        span = torch.where(unit >= 0.0, self.high - self.zero, self.zero - self.low)
        return self.zero + unit * span

    def forward(self, raw: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        unit = self.unit(raw)
        return self.command(unit), unit

    def inputs(self, commands: torch.Tensor) -> dict[str, torch.Tensor]:
        """The CPG inputs these commands set: block name (mu, nu, x_off, z_off) -> its (N, 4) columns."""
        return {b.name: commands[:, 4 * i : 4 * i + 4] for i, b in enumerate(self.blocks)}

    def describe(self) -> dict:
        """Plain data for metadata.json; ActionMap.from_description rebuilds the same map."""
        return {"action_scale": self.action_scale, "blocks": [vars(b) for b in self.blocks]}

    @classmethod
    def from_description(cls, description: dict) -> ActionMap:
        return cls([ActionBlock(**b) for b in description["blocks"]], description["action_scale"])
