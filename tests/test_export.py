"""Exported controllers (TorchScript, ONNX, plain weights + metadata) equal the live policy."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import onnxruntime
import pytest
import torch

from hiercpg.controller import METADATA_FORMAT, ControllerSpec, read_metadata
from hiercpg.cpg.actuation import PdGains
from hiercpg.envs.config import TerminationCfg
from hiercpg.envs.descending_env import DescendingEnv
from hiercpg.envs.legged_env import LeggedEnv
from hiercpg.export import export
from hiercpg.sim2sim import load_controller
from hiercpg.tasks import a1_descending
from hiercpg.tasks.hierarchy import env_factory
from tests.conftest import random_actor_file, small_cfg

make_descending_env = env_factory(DescendingEnv)


def live_commands(env: LeggedEnv, action: torch.Tensor) -> torch.Tensor:
    """What the env would give the CPG for a raw policy output."""
    env._apply_heads({"spinal": action})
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
    rebuilt, spec = load_controller(folder)
    assert torch.allclose(rebuilt(obs)[0], expected, atol=1e-5)
    assert spec.num_obs == 64 and spec.decimation == 10 and spec.physics_dt == 0.001
    assert spec.pd == PdGains(kp=100.0, kd=2.0, torque_limit=33.5) and spec.cpg == env.cfg.cpg
    assert spec.terminations == TerminationCfg() and spec.terminations.min_base_height == 0.12
    assert spec.joint_names[:3] == ("FR_hip_joint", "FR_thigh_joint", "FR_calf_joint")
    assert [t.name for t in spec.observation][:2] == ["cpg_r", "cpg_r_dot"]
    assert sum(t.size for t in spec.observation) == spec.num_obs
    assert [(h.name, h.num_obs) for h in spec.policy_heads()] == [("spinal", 64)]
    assert json.loads((folder / "metadata.json").read_text())["format"] == METADATA_FORMAT


def test_the_controller_spec_round_trips_and_names_what_is_missing(
    spinal_export: tuple[Path, torch.nn.Module], tmp_path: Path
) -> None:
    folder, _ = spinal_export
    spec = read_metadata(folder)
    data = json.loads((folder / "metadata.json").read_text())
    assert ControllerSpec.from_json(json.loads(json.dumps(spec.to_json()))) == spec
    del data["pd"]
    data["gains"] = 1
    with pytest.raises(ValueError, match=r"missing keys \['pd'\], unknown keys \['gains'\]"):
        ControllerSpec.from_json(data)
    with pytest.raises(ValueError, match="is not hiercpg controller metadata"):
        ControllerSpec.from_json({**data, "format": "hiercpg-controller-2"})
    edited = json.loads(json.dumps(spec.to_json()))
    edited["pd"]["kp_gain"] = 80.0  # a hand-edited nested key: named, not a TypeError
    with pytest.raises(ValueError, match=r"unknown keys \['kp_gain'\] in 'pd'"):
        ControllerSpec.from_json(edited)


def test_hierarchy_export_maps_obs_to_cpg_parameters_and_offsets(tmp_path: Path, cpu_device: str) -> None:
    spinal_env = LeggedEnv(small_cfg(1), cpu_device)
    random_actor_file(tmp_path / "spinal.pt", torch.zeros(1, spinal_env.num_obs), ["policy"], "a1_spinal", 1)
    cfg = dataclasses.replace(a1_descending.env_cfg(), num_envs=8, spinal_checkpoint=str(tmp_path / "spinal.pt"))
    env = make_descending_env(cfg, cpu_device)
    descending = random_actor_file(tmp_path / "desc.pt", torch.zeros(1, env.num_obs), ["policy"], "a1_descending", 2)
    folder = export(
        "a1_descending", tmp_path / "desc.pt", tmp_path / "exported", spinal_checkpoint=str(tmp_path / "spinal.pt")
    )
    obs = torch.randn(8, env.num_obs)
    groups = env._obs.__class__({"policy": obs, "spinal": obs[:, :64]}, batch_size=[8])
    with torch.inference_mode():
        spinal_raw, descending_raw = env.spinal_actor(groups), descending(groups)
    env._apply_heads({"spinal": spinal_raw, "descending": descending_raw})
    spinal_unit, offsets_unit = env.spinal_action.clone(), env.descending_action.clone()
    expected = torch.cat([env.cpg.mu, env.cpg.nu, env.cpg.x_off, env.cpg.z_off], dim=1)
    commands, actions = torch.jit.load(str(folder / "controller.pt"))(obs)
    assert commands.shape == (8, 16) and torch.allclose(commands, expected, atol=1e-5)
    assert torch.allclose(actions, torch.cat([spinal_unit, offsets_unit], dim=1), atol=1e-6)
    rebuilt, spec = load_controller(folder)
    heads = spec.policy_heads()
    assert (
        [(h.name, h.num_obs) for h in heads]
        == [("spinal", 64), ("descending", 318)]
        == [(h.name, h.num_obs) for h in rebuilt.heads]
    )
    assert heads[1].action_map.describe() == env.offset_map.describe() and spec.height_scan == cfg.height_scan
    assert spec.num_obs == env.num_obs
    assert torch.allclose(rebuilt(obs)[0], expected, atol=1e-5)
