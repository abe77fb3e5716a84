"""Building, loading and saving actors outside of a training run (eval, play, the frozen spinal policy)."""

from __future__ import annotations

from pathlib import Path

import torch
from rsl_rl.models import MLPModel
from rsl_rl.utils import resolve_callable
from tensordict import TensorDict

from hiercpg.rl.checkpoints import check_compatible, check_contract, load_safe, save_atomic
from hiercpg.rl.config import TrainCfg


def make_actor(obs: TensorDict, obs_groups: list[str], num_actions: int, train_cfg: TrainCfg) -> MLPModel:
    """An actor with the architecture of train_cfg, reading the given observation groups."""
    policy = train_cfg.policy
    rsl = train_cfg.to_rsl_rl()["actor"]
    model_class = resolve_callable(policy.actor_class)
    return model_class(
        obs,
        {"actor": obs_groups},
        "actor",
        num_actions,
        hidden_dims=policy.hidden_dims,
        activation=policy.activation,
        obs_normalization=policy.obs_normalization,
        distribution_cfg=rsl["distribution_cfg"],
        **dict(policy.actor_kwargs),
    )


def load_actor(
    path: str | Path,
    obs: TensorDict,
    obs_groups: list[str],
    num_actions: int,
    train_cfg: TrainCfg,
    task: str,
    device: str,
    contract: dict | None = None,
) -> MLPModel:
    """Actor weights (and observation normaliser) from a training checkpoint or an exported actor file.

    The file is loaded with weights_only=True and checked against the task and the sizes first, and, where
    both sides have one, against the env's policy contract (action map, height scan).
    """
    data = load_safe(path, map_location=device)
    num_obs = sum(obs[group].shape[1] for group in obs_groups)
    check_compatible(data, path, task, num_obs, num_actions)
    check_contract(data, path, contract)
    actor = make_actor(obs, obs_groups, num_actions, train_cfg).to(device)
    actor.load_state_dict(data["actor_state_dict"])
    actor.eval()
    return actor


def actor_record(
    actor: MLPModel,
    task: str,
    num_obs: int,
    num_actions: int,
    contract: dict | None = None,
    training: dict | None = None,
) -> dict:
    """What an actor file holds: the actor (weights + observation normaliser) and its infos; `training` says how
    it was trained where that is more than its task's recipe (runner.training_record)."""
    state = {k: v.detach().cpu() for k, v in actor.state_dict().items()}
    info = {"task": task, "num_obs": num_obs, "num_actions": num_actions, "contract": contract, "training": training}
    return {"actor_state_dict": state, "infos": info}


def save_actor(
    actor: MLPModel,
    path: str | Path,
    task: str,
    num_obs: int,
    num_actions: int,
    contract: dict | None = None,
    training: dict | None = None,
) -> None:
    """Write only the actor (actor_record), a small file for play and phase 2."""
    save_atomic(actor_record(actor, task, num_obs, num_actions, contract, training), path)


@torch.inference_mode()
def act(actor: MLPModel, obs: TensorDict) -> torch.Tensor:
    """Deterministic action (the distribution's mean)."""
    return actor(obs)
