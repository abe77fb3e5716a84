"""What turns network outputs into CPG commands (the action map and the policy heads shared by the envs, the
export and sim2sim) and what a trained policy is checked against when it is loaded (its contract)."""

from hiercpg.policies.action_map import ActionBlock, ActionMap, offset_blocks, rhythm_blocks
from hiercpg.policies.contract import policy_contract
from hiercpg.policies.heads import PolicyHead

__all__ = ["ActionBlock", "ActionMap", "PolicyHead", "offset_blocks", "policy_contract", "rhythm_blocks"]
