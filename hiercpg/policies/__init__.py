"""What turns network outputs into CPG commands: the action map shared by the envs, the export and sim2sim."""

from hiercpg.policies.action_map import ActionBlock, ActionMap, offset_blocks, rhythm_blocks

__all__ = ["ActionBlock", "ActionMap", "offset_blocks", "rhythm_blocks"]
