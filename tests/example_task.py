"""An example task in one file: the spinal task with a narrower command range and another reward weight.

Registering it is one line (the `register` call at the bottom); tests/test_registry.py builds and steps it.
"""

from __future__ import annotations

import dataclasses

from hiercpg.envs.config import CommandCfg, EnvCfg, RewardCfg
from hiercpg.envs.legged_env import LeggedEnv
from hiercpg.envs.rewards import RewardTerm
from hiercpg.rl.config import TrainCfg
from hiercpg.tasks import Task, a1_spinal, register, task_names
from hiercpg.tasks.a1_spinal import SPINAL_REWARDS

NAME = "a1_spinal_slow"


def env_cfg() -> EnvCfg:
    rewards = tuple(RewardTerm(t.name, t.function, 5.0) if t.name == "linear_velocity" else t for t in SPINAL_REWARDS)
    return dataclasses.replace(
        a1_spinal.env_cfg(), commands=CommandCfg(vx_range=(0.3, 0.8)), rewards=RewardCfg(terms=rewards)
    )


def train_cfg() -> TrainCfg:
    return TrainCfg(experiment_name=NAME, max_iterations=300)


if NAME not in task_names():
    register(Task(NAME, LeggedEnv, env_cfg, train_cfg, "Example: slow walking on flat ground"))
