"""The hierarchy as a list of policy heads.

Each head is one policy: it reads the observation's first `num_obs` columns and its action map turns its raw
output into some of the CPG's inputs (the blocks' names: mu, nu, x_off, z_off). The envs, the deployable
controller, the export and sim2sim all iterate over the same list: phase 1 has one head (spinal), phase 2 and 3
two (spinal, descending).
"""

from __future__ import annotations

from dataclasses import dataclass

from hiercpg.policies.action_map import ActionMap


@dataclass(frozen=True, eq=False)
class PolicyHead:
    """One policy of the hierarchy: its name, the observation columns it reads, the CPG inputs it sets."""

    name: str
    """'spinal' or 'descending'."""
    num_obs: int
    """It reads obs[:, :num_obs] (the spinal observation is the first columns of the descending one)."""
    action_map: ActionMap

    @property
    def weights_key(self) -> str:
        """Where an export's weights.pt keeps this head's actor."""
        return f"{self.name}_actor_state_dict"

    def describe(self) -> dict:
        """Plain data for metadata.json; PolicyHead.from_description rebuilds the same head."""
        return {"name": self.name, "num_obs": self.num_obs, "action_map": self.action_map.describe()}

    @classmethod
    def from_description(cls, description: dict) -> PolicyHead:
        return cls(description["name"], description["num_obs"], ActionMap.from_description(description["action_map"]))
