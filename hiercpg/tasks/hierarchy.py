"""What the hierarchical tasks share: the frozen spinal actor their envs run, built here from the task's
spinal checkpoint and handed to the env (the envs hold no training code)."""

from __future__ import annotations

from collections.abc import Callable

import torch
from tensordict import TensorDict

from hiercpg.envs.descending_env import DescendingEnv, DescendingEnvCfg, SpinalActorLoader
from hiercpg.rl.policy import load_actor
from hiercpg.tasks.a1_spinal import train_cfg as spinal_train_cfg

SPINAL_TASK = "a1_spinal"


def frozen_spinal_actor(checkpoint: str, device: str) -> SpinalActorLoader:
    """Loads a1_spinal's actor from checkpoint (an actor file or a training checkpoint), checked against
    a1_spinal's task, sizes and the env's spinal contract, reading the env's 'spinal' observation group."""

    def load(obs: TensorDict, num_actions: int, contract: dict) -> torch.nn.Module:
        train_cfg = spinal_train_cfg()
        return load_actor(checkpoint, obs, ["spinal"], num_actions, train_cfg, SPINAL_TASK, device, contract)

    return load


def env_factory(env_class: type[DescendingEnv]) -> Callable[[DescendingEnvCfg, str], DescendingEnv]:
    """A Task.env_factory: env_class with the frozen spinal actor of the config's spinal_checkpoint."""

    def make(cfg: DescendingEnvCfg, device: str) -> DescendingEnv:
        return env_class(cfg, device, frozen_spinal_actor(cfg.spinal_checkpoint, device))

    return make
