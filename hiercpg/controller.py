"""The deployable controller: observation -> CPG commands, for one policy or the whole hierarchy.

`CpgController` holds the spinal actor (and, for phase 2, the descending actor) with their observation
normalisers, and maps their outputs through the envs' own ActionMaps (x action_scale, clip to [-1, 1],
onto the CPG ranges). It is what `hiercpg.export` writes as TorchScript and ONNX, and what `hiercpg.sim2sim`
runs, rebuilt from plain tensors and a JSON metadata file so that loading it never runs foreign code.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import torch
from torch import nn

from hiercpg.cli import read_json
from hiercpg.cpg import CpgCfg, LegGeometry
from hiercpg.cpg.actuation import PdGains
from hiercpg.envs.config import HeightScanCfg, TerminationCfg
from hiercpg.policies import ActionMap
from hiercpg.rl.config import PolicyCfg

METADATA_FORMAT = "hiercpg-controller-4"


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


@dataclass(frozen=True)
class ObservationEntry:
    """One observation term of the exported layout: its name, width, scale, noise, sensor group and the function
    of hiercpg.envs.observations that computes it."""

    name: str
    size: int
    scale: float
    noise: float
    group: str
    function: str


# The spec's fields that hold config dataclasses (rebuilt from their JSON form on load).
_NESTED = {
    "cpg": CpgCfg,
    "pd": PdGains,
    "leg_geometry": LegGeometry,
    "terminations": TerminationCfg,
    "height_scan": HeightScanCfg,
    "policy": PolicyCfg,
}


@dataclass(frozen=True)
class ControllerSpec:
    """The deployment contract of an exported controller, written as metadata.json: what the observation
    holds, how the outputs map to CPG commands, the timing, the PD law, the leg geometry and the fall rule.
    hiercpg.sim2sim runs from this and the weights alone."""

    task: str
    num_obs: int
    num_spinal_obs: int
    observation: tuple[ObservationEntry, ...]
    observation_clip: float
    outputs: str
    spinal_action_map: dict
    """ActionMap.describe() of the spinal policy's outputs."""
    offset_action_map: dict | None
    """ActionMap.describe() of the descending policy's outputs; None for a spinal-only controller."""
    cpg: CpgCfg
    pd: PdGains
    leg_geometry: LegGeometry
    physics_dt: float
    decimation: int
    joint_names: tuple[str, ...]
    default_joint_pos: tuple[float, ...]
    base_height: float
    contact_force_threshold: float
    terminations: TerminationCfg
    height_scan: HeightScanCfg | None
    policy: PolicyCfg

    @property
    def policy_dt(self) -> float:
        return self.physics_dt * self.decimation

    @property
    def num_height_points(self) -> int:
        return 0 if self.height_scan is None else len(self.height_scan.x) * len(self.height_scan.y)

    def spinal_map(self) -> ActionMap:
        return ActionMap.from_description(self.spinal_action_map)

    def offset_map(self) -> ActionMap | None:
        return None if self.offset_action_map is None else ActionMap.from_description(self.offset_action_map)

    def to_json(self) -> dict:
        return {"format": METADATA_FORMAT, **dataclasses.asdict(self)}

    @classmethod
    def from_json(cls, data: dict, source: str = "metadata") -> ControllerSpec:
        """The spec of a to_json() dict; a ValueError that names missing or unknown keys otherwise."""
        if not isinstance(data, dict) or data.get("format") != METADATA_FORMAT:
            raise ValueError(f"'{source}' is not hiercpg controller metadata (format {METADATA_FORMAT})")
        names = {f.name for f in dataclasses.fields(cls)}
        missing, unknown = sorted(names - set(data)), sorted(set(data) - names - {"format"})
        if missing or unknown:
            raise ValueError(f"'{source}': missing keys {missing}, unknown keys {unknown}")
        plain = ("spinal_action_map", "offset_action_map")  # ActionMap.describe() form, JSON as it is
        values = {name: data[name] if name in plain else _tuples(data[name]) for name in names}
        for name, config in _NESTED.items():
            if values[name] is not None:
                unknown = sorted(set(values[name]) - {f.name for f in dataclasses.fields(config)})
                if unknown:
                    raise ValueError(f"'{source}': unknown keys {unknown} in '{name}'")
                values[name] = config(**values[name])
        values["observation"] = tuple(ObservationEntry(**entry) for entry in data["observation"])
        return cls(**values)


def _tuples(value: object) -> object:
    """JSON lists back to the tuples the frozen configs hold (dicts inside are converted too)."""
    if isinstance(value, list):
        return tuple(_tuples(v) for v in value)
    if isinstance(value, dict):
        return {k: _tuples(v) for k, v in value.items()}
    return value


def write_metadata(path: Path, spec: ControllerSpec) -> None:
    """metadata.json beside the exported files."""
    path.write_text(json.dumps(spec.to_json(), indent=2))


def read_metadata(path: Path) -> ControllerSpec:
    """The spec of an export folder, with a clear error for anything else."""
    file = path / "metadata.json"
    if not file.is_file():
        raise ValueError(f"'{path}' is not a hiercpg export folder (no metadata.json)")
    return ControllerSpec.from_json(read_json(file, "controller metadata"), str(file))
