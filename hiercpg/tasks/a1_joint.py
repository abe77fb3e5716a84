"""Phase 3 (beyond the paper, its "concurrently training both policies online"): the climbing hierarchy
fine-tuned jointly from the committed spinal and climbing policies (hiercpg.rl.joint_actor says how).

Same env, terrain and rewards as a1_descending_climb; the action is (mu, nu, x_off, z_off). A smaller
learning rate than phase 2 (a fine-tuning start) and an L2 trust region on the spinal head.
"""

from __future__ import annotations

import dataclasses

from hiercpg import committed_policy
from hiercpg.envs.joint_env import JointEnv
from hiercpg.rl.config import PolicyCfg, PpoCfg, TrainCfg
from hiercpg.tasks import a1_descending_climb

ENV_CLASS = JointEnv

SPINAL_ANCHOR = 1.0
"""Weight of the L2 pull of the spinal head towards its phase-1 weights (gradient + anchor x (w - w_1))."""


def env_cfg():
    return a1_descending_climb.env_cfg()


def train_cfg() -> TrainCfg:
    """PPO from both committed actors; a fresh critic, learning rate 3e-4 (KL-adaptive from there)."""
    actor_kwargs = (
        ("spinal_checkpoint", str(committed_policy("a1_spinal"))),
        ("descending_checkpoint", str(committed_policy("a1_descending_climb"))),
        ("anchor", SPINAL_ANCHOR),
    )
    base = a1_descending_climb.train_cfg()
    return dataclasses.replace(
        base,
        experiment_name="a1_joint",
        max_iterations=500,
        algorithm=dataclasses.replace(PpoCfg(), learning_rate=3e-4),
        policy=PolicyCfg(init_std=0.5, actor_class="hiercpg.rl.joint_actor:JointActor", actor_kwargs=actor_kwargs),
    )
