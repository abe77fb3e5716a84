"""Phase 2's previous recipe, kept while its committed policy is the one to compare with: a1_descending
with z_off to +0.20 m, without the heading, with the scan to 0.5 m ahead, linear curriculum levels, equal type
shares and uniform commands (hiercpg.tasks.a1_descending.previous_recipe)."""

from __future__ import annotations

import dataclasses

from hiercpg.envs.descending_env import DescendingEnv, DescendingEnvCfg
from hiercpg.rl.config import TrainCfg
from hiercpg.tasks import a1_descending

ENV_CLASS = DescendingEnv


def env_cfg() -> DescendingEnvCfg:
    return a1_descending.previous_recipe()


def train_cfg() -> TrainCfg:
    """a1_descending's PPO and networks in one stage of 700 iterations, as this recipe was trained."""
    return dataclasses.replace(
        a1_descending.train_cfg(), experiment_name="a1_descending_climb", max_iterations=700, stages=()
    )
