"""What the hierarchical tasks share: the frozen spinal actor their envs run, built here from the task's
spinal checkpoint and handed to the env (the envs hold no training code)."""

from __future__ import annotations

from collections.abc import Callable

import torch
from tensordict import TensorDict

from hiercpg.envs.descending_env import DescendingEnv, DescendingEnvCfg, SpinalActorLoader
from hiercpg.rl.config import TrainCfg
from hiercpg.rl.joint_actor import JointActor
from hiercpg.rl.policy import load_actor
from hiercpg.tasks.a1_spinal import train_cfg as spinal_train_cfg

SPINAL_TASK = "a1_spinal"


def frozen_spinal_heads(env: DescendingEnv, actor: torch.nn.Module, train_cfg: TrainCfg) -> dict[str, torch.nn.Module]:
    """Phase 2's actors by head (a Task.head_actors): the env's frozen spinal actor, the trained descending one."""
    return {"spinal": env.spinal_actor, "descending": actor}


def joint_heads(env: DescendingEnv, actor: JointActor, train_cfg: TrainCfg) -> dict[str, torch.nn.Module]:
    """Phase 3's (a Task.head_actors): the spinal and the descending actor the joint actor is made of."""
    spinal, descending = actor.split(env.get_observations(), train_cfg)
    return {"spinal": spinal, "descending": descending}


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
