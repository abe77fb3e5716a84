"""Exported controllers (TorchScript, ONNX, plain weights + metadata) equal the live policy."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import onnxruntime
import pytest
import torch

from hiercpg.envs.descending_env import DescendingEnv, DescendingEnvCfg
from hiercpg.envs.legged_env import LeggedEnv
from hiercpg.export import export
from hiercpg.sim2sim import load_controller
from tests.conftest import random_actor_file, small_cfg


def live_commands(env: LeggedEnv, action: torch.Tensor) -> torch.Tensor:
    """What the env would give the CPG for a raw policy output."""
    env._apply_spinal(action)
    return torch.cat([env.cpg.mu, env.cpg.nu], dim=1).clone()


@pytest.fixture(scope="module")
def spinal_export(tmp_path_factory: pytest.TempPathFactory, cpu_device: str) -> tuple[Path, torch.nn.Module]:
    root = tmp_path_factory.mktemp("spinal")
    env = LeggedEnv(small_cfg(1), cpu_device)
    actor = random_actor_file(root / "actor.pt", torch.zeros(1, env.num_obs), ["policy"], "a1_spinal", 0)
    return export("a1_spinal", root / "actor.pt", root / "exported"), actor


def test_spinal_export_matches_the_live_policy(spinal_export: tuple[Path, torch.nn.Module], cpu_device: str) -> None:
    folder, actor = spinal_export
    env = LeggedEnv(small_cfg(16), cpu_device)
    obs = torch.randn(16, env.num_obs) * 2
    with torch.inference_mode():
        expected = live_commands(env, actor(env._obs.__class__({"policy": obs}, batch_size=[16])))
    scripted = torch.jit.load(str(folder / "controller.pt"))
    commands, actions = scripted(obs)
    assert torch.allclose(commands, expected, atol=1e-5)
    assert actions.abs().max() <= 1.0
    session = onnxruntime.InferenceSession(str(folder / "controller.onnx"))
    for row in range(3):
        onnx_commands = session.run(["cpg_commands"], {"obs": obs[row : row + 1].numpy()})[0]
        assert np.allclose(onnx_commands, expected[row : row + 1].numpy(), atol=1e-4)
    rebuilt, metadata = load_controller(folder)
    assert torch.allclose(rebuilt(obs)[0], expected, atol=1e-5)
    assert metadata["num_obs"] == 64 and metadata["decimation"] == 10 and metadata["physics_dt"] == 0.001
    assert metadata["pd"] == {"kp": 100.0, "kd": 2.0, "torque_limit": 33.5}
    assert metadata["terminations"] == {"trunk_contact": True, "max_tilt": 1.0, "min_base_height": 0.15}
    assert metadata["joint_names"][:3] == ["FR_hip_joint", "FR_thigh_joint", "FR_calf_joint"]
    assert [t["name"] for t in metadata["observation"]][:2] == ["cpg_r", "cpg_r_dot"]
    assert json.loads((folder / "metadata.json").read_text())["format"] == "hiercpg-controller-2"


def test_hierarchy_export_maps_obs_to_cpg_parameters_and_offsets(tmp_path: Path, cpu_device: str) -> None:
    spinal_env = LeggedEnv(small_cfg(1), cpu_device)
    random_actor_file(tmp_path / "spinal.pt", torch.zeros(1, spinal_env.num_obs), ["policy"], "a1_spinal", 1)
    cfg = dataclasses.replace(DescendingEnvCfg(), num_envs=8, spinal_checkpoint=str(tmp_path / "spinal.pt"))
    env = DescendingEnv(cfg, cpu_device)
    descending = random_actor_file(tmp_path / "desc.pt", torch.zeros(1, env.num_obs), ["policy"], "a1_descending", 2)
    folder = export(
        "a1_descending", tmp_path / "desc.pt", tmp_path / "exported", spinal_checkpoint=str(tmp_path / "spinal.pt")
    )
    obs = torch.randn(8, env.num_obs)
    groups = env._obs.__class__({"policy": obs, "spinal": obs[:, :64]}, batch_size=[8])
    with torch.inference_mode():
        spinal_raw, descending_raw = env.spinal_actor(groups), descending(groups)
    env._apply_spinal(spinal_raw)
    _, offsets_unit = env.offset_map(descending_raw)
    env.cpg.set_offsets(*env.offset_map.command(offsets_unit).split(4, dim=1))
    spinal_unit = env.spinal_action.clone()
    expected = torch.cat([env.cpg.mu, env.cpg.nu, env.cpg.x_off, env.cpg.z_off], dim=1)
    commands, actions = torch.jit.load(str(folder / "controller.pt"))(obs)
    assert commands.shape == (8, 16) and torch.allclose(commands, expected, atol=1e-5)
    assert torch.allclose(actions, torch.cat([spinal_unit, offsets_unit], dim=1), atol=1e-6)
    rebuilt, metadata = load_controller(folder)
    assert rebuilt.hierarchical and metadata["num_obs"] == 251 and metadata["num_spinal_obs"] == 64
    assert torch.allclose(rebuilt(obs)[0], expected, atol=1e-5)
