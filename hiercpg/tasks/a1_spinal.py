"""Phase 1 (Section III-A): the spinal policy outputs mu, nu of the four oscillators on flat ground."""

from __future__ import annotations

from hiercpg.envs.config import EnvCfg
from hiercpg.envs.legged_env import LeggedEnv
from hiercpg.rl.config import TrainCfg

ENV_CLASS = LeggedEnv


def env_cfg() -> EnvCfg:
    """Flat ground, commands vx in [0.5, 2.0] m/s, the rewards of Table I (phase 1)."""
    return EnvCfg()


def train_cfg() -> TrainCfg:
    """legged_gym's PPO with the paper's [512, 256, 128] networks."""
    return TrainCfg(experiment_name="a1_spinal", max_iterations=1000)
