"""The deployable controller: observation -> CPG commands, for one policy or the whole hierarchy.

`CpgController` holds the spinal actor (and, for phase 2, the descending actor) with their observation
normalisers, and maps their outputs through the envs' own ActionMaps (x action_scale, clip to [-1, 1],
onto the CPG ranges). It is what `hiercpg.export` writes as TorchScript and ONNX, and what `hiercpg.sim2sim`
runs, rebuilt from plain tensors and a JSON metadata file so that loading it never runs foreign code.
"""

from __future__ import annotations

import json
from pathlib import Path

import torch
from torch import nn

from hiercpg.cli import read_json
from hiercpg.policies import ActionMap

METADATA_FORMAT = "hiercpg-controller-2"


class CpgController(nn.Module):
    """obs (N, num_obs) -> (cpg_commands (N, 8 or 16), actions (N, 8 or 16)).

    cpg_commands: mu (4), nu (4) [rad/s], then for the hierarchy x_off (4), z_off (4) [m], legs FR FL RR RL.
    actions: the same in [-1, 1] action units (the spinal part is what the observation's last_action holds).
    Each policy's output goes through its ActionMap, the same module the envs use.
    """

    def __init__(
        self,
        spinal: nn.Module,
        num_spinal_obs: int,
        spinal_map: ActionMap,
        descending: nn.Module | None = None,
        offset_map: ActionMap | None = None,
    ) -> None:
        super().__init__()
        if (descending is None) != (offset_map is None):
            raise ValueError("a descending actor needs its offset action map, and only it")
        self.spinal = spinal
        self.spinal_map = spinal_map
        self.hierarchical = descending is not None
        # Without a descending policy, an empty offset block: the same forward, nothing appended.
        self.descending = descending if descending is not None else _NoOffsets()
        self.offset_map = offset_map if offset_map is not None else ActionMap((), 1.0)
        self.num_spinal_obs = num_spinal_obs

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        commands, actions = self.spinal_map(self.spinal(obs[:, : self.num_spinal_obs]))
        offsets, offset_actions = self.offset_map(self.descending(obs))
        return torch.cat([commands, offsets], dim=1), torch.cat([actions, offset_actions], dim=1)


class _NoOffsets(nn.Module):
    """The descending actor of a spinal-only controller: no outputs."""

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return obs[:, :0]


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
