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


ROBUST_TRACKING_SIGMA = 0.05
"""Tighter than the paper's 0.25. The distance reward is capped at |v_cmd| dt, so running slow costs
linearly and running fast costs only the tracking term, which at sigma 0.25 is nearly flat near the
command: on randomised robots, whose speed under one action varies more, the best return then lies above
the command (the first robust run ran 0.05-0.12 m/s fast on every model, the nominal one included)."""


def env_cfg() -> EnvCfg:
    base = a1_spinal.env_cfg()
    params = dataclasses.replace(base.rewards.params, tracking_sigma=ROBUST_TRACKING_SIGMA)
    rewards = dataclasses.replace(base.rewards, params=params)
    return dataclasses.replace(base, randomization=ROBUST, rewards=rewards)


def train_cfg() -> TrainCfg:
    """Phase 1's PPO, a longer run: a harder, varied task."""
    return dataclasses.replace(a1_spinal.train_cfg(), experiment_name="a1_spinal_robust", max_iterations=1500)
