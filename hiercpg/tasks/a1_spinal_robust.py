"""Phase 1, robust variant (beyond the paper): the spinal task on randomised robots, for transfer.

Each episode draws a robot from hiercpg.envs.randomization.ROBUST (masses, payload, CoM, friction, motor
strength, PD gains, joint damping and armature) and pushes it every few seconds; the sim-to-sim presets
(python -m hiercpg.sim2sim --perturb ...) test the exported controller on perturbed MJCF copies.
"""

from __future__ import annotations

import dataclasses

from hiercpg.envs.config import EnvCfg
from hiercpg.envs.legged_env import LeggedEnv
from hiercpg.envs.randomization import ROBUST
from hiercpg.rl.config import TrainCfg
from hiercpg.tasks import a1_spinal

ENV_CLASS = LeggedEnv


def env_cfg() -> EnvCfg:
    return dataclasses.replace(a1_spinal.env_cfg(), randomization=ROBUST)


def train_cfg() -> TrainCfg:
    """Phase 1's PPO, a longer run: a harder, varied task."""
    return dataclasses.replace(a1_spinal.train_cfg(), experiment_name="a1_spinal_robust", max_iterations=1500)
