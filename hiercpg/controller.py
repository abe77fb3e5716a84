"""The deployable controller: observation -> CPG commands, for one policy or the whole hierarchy.

`CpgController` holds the spinal actor (and, for phase 2, the descending actor) with their observation
normalisers, and maps their outputs exactly as the env does (x action_scale, clip to [-1, 1], onto the
CPG ranges). It is what `hiercpg.export` writes as TorchScript and ONNX, and what `hiercpg.sim2sim`
runs, rebuilt from plain tensors and a JSON metadata file so that loading it never runs foreign code.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import torch
from torch import nn

from hiercpg.cli import read_json

METADATA_FORMAT = "hiercpg-controller-1"


class CpgController(nn.Module):
    """obs (N, num_obs) -> (cpg_commands (N, 8 or 16), actions (N, 8 or 16)).

    cpg_commands: mu (4), nu (4) [rad/s], then for the hierarchy x_off (4), z_off (4) [m], legs FR FL RR RL.
    actions: the same in [-1, 1] action units (the spinal part is what the observation's last_action holds).
    """

    def __init__(
        self,
        spinal: nn.Module,
        num_spinal_obs: int,
        action_scale: float,
        cpg_cfg: dict,
        descending: nn.Module | None = None,
    ) -> None:
        super().__init__()
        self.spinal = spinal
        self.descending = descending if descending is not None else nn.Identity()
        self.hierarchical = descending is not None
        self.num_spinal_obs = num_spinal_obs
        self.action_scale = action_scale
        two_pi = 2.0 * math.pi
        low = [cpg_cfg["amplitude_range"][0]] * 4 + [two_pi * cpg_cfg["frequency_range_hz"][0]] * 4
        high = [cpg_cfg["amplitude_range"][1]] * 4 + [two_pi * cpg_cfg["frequency_range_hz"][1]] * 4
        if self.hierarchical:
            low += [cpg_cfg["x_offset_range"][0]] * 4 + [cpg_cfg["z_offset_range"][0]] * 4
            high += [cpg_cfg["x_offset_range"][1]] * 4 + [cpg_cfg["z_offset_range"][1]] * 4
        self.register_buffer("low", torch.tensor(low))
        self.register_buffer("high", torch.tensor(high))

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        actions = (self.spinal(obs[:, : self.num_spinal_obs]) * self.action_scale).clamp(-1.0, 1.0)
        if self.hierarchical:
            offsets = (self.descending(obs) * self.action_scale).clamp(-1.0, 1.0)
            actions = torch.cat([actions, offsets], dim=1)
        commands = self.low + 0.5 * (actions + 1.0) * (self.high - self.low)
        return commands, actions


def write_metadata(path: Path, metadata: dict) -> None:
    """JSON metadata beside the exported files."""
    path.write_text(json.dumps({"format": METADATA_FORMAT, **metadata}, indent=2))


def read_metadata(path: Path) -> dict:
    """Metadata of an export folder, with a clear error for anything else."""
    file = path / "metadata.json"
    if not file.is_file():
        raise ValueError(f"'{path}' is not a hiercpg export folder (no metadata.json)")
    metadata = read_json(file, "controller metadata")
    if not isinstance(metadata, dict) or metadata.get("format") != METADATA_FORMAT:
        raise ValueError(f"'{file}' is not hiercpg controller metadata")
    return metadata
