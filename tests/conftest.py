"""Shared fixtures: small CPU environments (warp compiles its kernels once, then caches them)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict

from hiercpg.envs.config import EnvCfg, InitStateCfg, ObservationCfg
from hiercpg.rl.config import TrainCfg
from hiercpg.rl.policy import make_actor, save_actor
from hiercpg.sim import resolve_device
from hiercpg.tasks import a1_spinal

CPU = "cpu"


def small_cfg(num_envs: int = 4, **changes: object) -> EnvCfg:
    """A deterministic-start flat env config with few worlds."""
    quiet_start = InitStateCfg(
        xy_range=0.0, roll_pitch_range=0.0, joint_pos_range=0.0, base_lin_vel_range=0.0, base_ang_vel_range=0.0
    )
    return dataclasses.replace(a1_spinal.env_cfg(), num_envs=num_envs, init_state=quiet_start, **changes)


def quiet_observations() -> ObservationCfg:
    """The spinal task's observation terms without observation noise (deterministic comparisons)."""
    return dataclasses.replace(a1_spinal.env_cfg().observations, add_noise=False)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Tests marked `gpu` run only where torch sees a CUDA GPU (python -m pytest -m gpu on the GPU machine)."""
    if torch.cuda.is_available():
        return
    skip = pytest.mark.skip(reason="needs a CUDA GPU (marker: gpu)")
    for item in items:
        if "gpu" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def cpu_device() -> str:
    return resolve_device(CPU)


def random_actor_file(path: Path, obs: torch.Tensor, groups: list[str], task: str, seed: int) -> torch.nn.Module:
    """A randomly initialised actor (with random normaliser statistics), saved as an actor file."""
    torch.manual_seed(seed)
    actor = make_actor(TensorDict({groups[0]: obs}, batch_size=[obs.shape[0]]), groups, 8, TrainCfg())
    # Non-trivial normaliser statistics, so that the export must carry them.
    actor.obs_normalizer._mean.uniform_(-0.5, 0.5)
    actor.obs_normalizer._std.uniform_(0.5, 2.0)
    save_actor(actor, path, task, obs.shape[1], 8)
    return actor.eval()
