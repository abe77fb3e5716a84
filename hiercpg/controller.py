"""The deployable controller: observation -> CPG commands, for one policy or the whole hierarchy.

`CpgController` holds one actor per policy head (the spinal one; for phase 2 and 3 the descending one too) with
their observation normalisers, and maps their outputs through the heads' ActionMaps, the envs' own (x action_scale,
clip to [-1, 1], onto the CPG ranges). It is what `hiercpg.export` writes as TorchScript and ONNX, and what
`hiercpg.sim2sim` runs, rebuilt from plain tensors and a JSON metadata file so that loading it never runs foreign code.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import torch
from torch import nn

from hiercpg.cli import read_json
from hiercpg.cpg import CpgCfg, LegGeometry
from hiercpg.cpg.actuation import PdGains
from hiercpg.envs.config import HeightScanCfg, TerminationCfg
from hiercpg.policies import ActionMap, PolicyHead
from hiercpg.rl.config import PolicyCfg

METADATA_FORMAT = "hiercpg-controller-5"


class CpgController(nn.Module):
    """obs (N, num_obs) -> (cpg_commands, actions), each the policy heads' outputs in the heads' order.

    cpg_commands: mu (4), nu (4) [rad/s] of the spinal head, then for the hierarchy x_off (4), z_off (4) [m] of the
    descending head, legs FR FL RR RL. actions: the same in [-1, 1] action units (what the observation's
    last-action terms hold). Each head reads the observation's first columns and maps its actor's output
    through its ActionMap, the same module the envs use.
    """

    __jit_ignored_attributes__: ClassVar[list[str]] = ["heads"]  # plain data for Python callers, not scripted

    def __init__(self, heads: Sequence[tuple[PolicyHead, nn.Module]]) -> None:
        super().__init__()
        if not heads:
            raise ValueError("a controller needs at least one policy head")
        self.heads = tuple(head for head, _ in heads)
        self.policies = nn.ModuleList([_HeadPolicy(actor, head.num_obs, head.action_map) for head, actor in heads])

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        commands, actions = [], []
        for policy in self.policies:
            head_commands, head_actions = policy(obs)
            commands.append(head_commands)
            actions.append(head_actions)
        return torch.cat(commands, dim=1), torch.cat(actions, dim=1)

    def by_head(self, outputs: torch.Tensor) -> dict[str, torch.Tensor]:
        """forward()'s commands or actions split into each head's columns, keyed by head name."""
        sizes = [head.action_map.size for head in self.heads]
        return {head.name: part for head, part in zip(self.heads, outputs.split(sizes, dim=1), strict=True)}

    def cpg_inputs(self, commands: torch.Tensor) -> dict[str, torch.Tensor]:
        """forward()'s commands as the CPG inputs they set (mu, nu, and for the hierarchy x_off, z_off)."""
        by_head = self.by_head(commands)
        inputs: dict[str, torch.Tensor] = {}
        for head in self.heads:
            inputs.update(head.action_map.inputs(by_head[head.name]))
        return inputs


class _HeadPolicy(nn.Module):
    """One head in the controller: its actor on the observation's first num_obs columns, then its action map."""

    def __init__(self, actor: nn.Module, num_obs: int, action_map: ActionMap) -> None:
        super().__init__()
        self.actor = actor
        self.num_obs = num_obs
        self.action_map = action_map

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.action_map(self.actor(obs[:, : self.num_obs]))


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
    observation: tuple[ObservationEntry, ...]
    observation_clip: float
    outputs: str
    heads: tuple[dict, ...]
    """PolicyHead.describe() of each policy, in the order the controller runs them."""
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

    def policy_heads(self) -> tuple[PolicyHead, ...]:
        return tuple(PolicyHead.from_description(head) for head in self.heads)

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
        # The heads stay in their describe() form, JSON as it is (a tuple of dicts).
        values = {name: tuple(data[name]) if name == "heads" else _tuples(data[name]) for name in names}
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
