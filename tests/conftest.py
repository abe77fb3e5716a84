"""Shared fixtures: small CPU environments (warp compiles its kernels once, then caches them)."""

from __future__ import annotations

import dataclasses

import pytest

from hiercpg.envs.config import EnvCfg, InitStateCfg
from hiercpg.sim import resolve_device

CPU = "cpu"


def small_cfg(num_envs: int = 4, **changes: object) -> EnvCfg:
    """A deterministic-start flat env config with few worlds."""
    quiet_start = InitStateCfg(
        xy_range=0.0, roll_pitch_range=0.0, joint_pos_range=0.0, base_lin_vel_range=0.0, base_ang_vel_range=0.0
    )
    return dataclasses.replace(EnvCfg(), num_envs=num_envs, init_state=quiet_start, **changes)


@pytest.fixture(scope="session")
def cpu_device() -> str:
    return resolve_device(CPU)
