"""Phase 3: the hierarchy with both policies learning (hiercpg.rl.joint_actor.JointActor).

The action is the spinal policy's (mu, nu) followed by the descending policy's (x_off, z_off), both in
their phase 1/2 units; everything else is phase 2's env (the frozen spinal actor it loads is not used).
"""

from __future__ import annotations

import torch

from hiercpg.envs.descending_env import DescendingEnv


class JointEnv(DescendingEnv):
    """Actions (N, 16): spinal raw output (8), then descending raw output (8)."""

    num_actions = 16
    offset_actions = slice(8, 16)

    def _apply_actions(self, actions: torch.Tensor) -> None:
        self._apply_heads({"spinal": actions[:, :8], "descending": actions[:, self.offset_actions]})
