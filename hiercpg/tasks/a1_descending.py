"""Phase 2 (Sections III-B, III-C): descending modulation over the frozen spinal policy, on curriculum terrain."""

from __future__ import annotations

from hiercpg.envs.descending_env import DescendingEnv, DescendingEnvCfg
from hiercpg.rl.config import TrainCfg

ENV_CLASS = DescendingEnv


def env_cfg() -> DescendingEnvCfg:
    """Stairs up/down, platforms, gaps and uneven ground in 10 levels; commands vx in [0.5, 2.0] m/s."""
    return DescendingEnvCfg()


def train_cfg() -> TrainCfg:
    """The same PPO and [512, 256, 128] networks as phase 1."""
    return TrainCfg(experiment_name="a1_descending", max_iterations=1500, cpu_max_iterations=10, cpu_num_envs=40)
