"""Phase 2: the frozen spinal actor, the hierarchical step, the height map and clear checkpoint errors."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from hiercpg import ROOT_DIR
from hiercpg.envs.descending_env import DescendingEnv, DescendingEnvCfg
from hiercpg.envs.legged_env import LeggedEnv
from hiercpg.rl.checkpoints import CheckpointError
from hiercpg.rl.config import TrainCfg
from hiercpg.rl.policy import make_actor, save_actor
from hiercpg.tasks import a1_descending
from hiercpg.tasks.hierarchy import env_factory
from hiercpg.terrain import CurriculumTerrainCfg
from tests.conftest import small_cfg

make_descending_env = env_factory(DescendingEnv)


@pytest.fixture(scope="module")
def spinal_file(tmp_path_factory: pytest.TempPathFactory, cpu_device: str) -> Path:
    """A randomly initialised spinal actor saved the way export does it."""
    env = LeggedEnv(small_cfg(1), cpu_device)
    torch.manual_seed(0)
    actor = make_actor(env.get_observations(), ["policy"], 8, TrainCfg())
    path = tmp_path_factory.mktemp("policies") / "a1_spinal.pt"
    save_actor(actor, path, "a1_spinal", env.num_obs, env.num_actions)
    return path


def descending_cfg(spinal: Path, num_envs: int = 5) -> DescendingEnvCfg:
    return dataclasses.replace(a1_descending.env_cfg(), num_envs=num_envs, spinal_checkpoint=str(spinal))


def test_observation_groups_and_the_spinal_slice(spinal_file: Path, cpu_device: str) -> None:
    env = make_descending_env(descending_cfg(spinal_file), cpu_device)
    obs = env.get_observations()
    scan = env.cfg.height_scan
    assert env.num_obs == 64 + 1 + len(scan.x) * len(scan.y) == 64 + 1 + 23 * 11  # spinal, heading, height map
    assert obs["policy"].shape == (5, env.num_obs)
    assert torch.equal(obs["spinal"], obs["policy"][:, :64])
    assert env.num_actions == 8


def test_actions_drive_the_offsets_and_the_spinal_actor_drives_the_cpg(spinal_file: Path, cpu_device: str) -> None:
    env = make_descending_env(descending_cfg(spinal_file), cpu_device)
    spinal_obs = env.get_observations()["spinal"].clone()
    scale = env.cfg.offsets.action_scale
    env.step(torch.full((5, 8), 1.0 / scale))  # unit action +1: the top of both offset ranges
    cfg = env.cfg.offsets
    assert torch.allclose(env.cpg.x_off, torch.full((5, 4), cfg.x_range[1]))
    assert torch.allclose(env.cpg.z_off, torch.full((5, 4), cfg.z_range[1]))
    spinal_obs = env.get_observations()["spinal"].clone()
    env.step(torch.full((5, 8), -0.5 / scale))  # unit -0.5: half way to the bottom of each range
    assert torch.allclose(env.cpg.z_off, torch.full((5, 4), 0.5 * cfg.z_range[0]))
    assert torch.allclose(env.descending_action, torch.full((5, 8), -0.5))
    with torch.inference_mode():
        expected = (env.spinal_actor(env._obs.__class__({"spinal": spinal_obs}, batch_size=[5])) * 0.25).clamp(-1, 1)
    assert torch.allclose(env.spinal_action, expected, atol=1e-6)


def test_height_map_matches_the_terrain_in_front_of_the_robot(spinal_file: Path, cpu_device: str) -> None:
    env = make_descending_env(descending_cfg(spinal_file), cpu_device)
    env.sim.qpos[:, 0] = 1.0  # stairs start at 1.24 m: the scan (x = 0.7 .. 1.8) sees flat, then risers
    env.sim.qpos[:, 3:7] = torch.tensor([1.0, 0.0, 0.0, 0.0])
    heights = env._height_map().view(5, 23, 11)
    stairs_up = env.terrain.types == 0
    row = heights[stairs_up][0, :, 5]
    assert torch.allclose(row[:11], torch.zeros(11))  # x = 0.70 .. 1.20: start zone
    assert (torch.diff(row) >= -1e-6).all() and row[-1] > 0  # climbing


def test_a_training_iteration_leaves_the_spinal_actor_unchanged(spinal_file: Path, tmp_path: Path) -> None:
    before = torch.load(spinal_file, weights_only=True)["actor_state_dict"]
    result = subprocess.run(
        [
            sys.executable,
            str(ROOT_DIR / "train.py"),
            "--task",
            "a1_descending",
            "--num_envs",
            "5",
            "--max_iterations",
            "1",
            "--device",
            "cpu",
            "--log_root",
            str(tmp_path),
            "--spinal_checkpoint",
            str(spinal_file),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT_DIR,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    (run,) = list((tmp_path / "a1_descending").iterdir())
    saved = torch.load(run / "model_0.pt", weights_only=True)
    assert saved["actor_state_dict"]["mlp.0.weight"].shape == (512, 318)  # the learner is the descending actor
    after = torch.load(spinal_file, weights_only=True)["actor_state_dict"]
    assert all(torch.equal(before[k], after[k]) for k in before)


def test_frozen_actor_gets_no_gradient(spinal_file: Path, cpu_device: str) -> None:
    env = make_descending_env(descending_cfg(spinal_file, 2), cpu_device)
    assert all(not p.requires_grad for p in env.spinal_actor.parameters())
    assert not env.spinal_actor.training


def test_missing_or_mismatched_spinal_checkpoint_is_a_clear_error(tmp_path: Path, cpu_device: str) -> None:
    with pytest.raises(CheckpointError, match="does not exist"):
        make_descending_env(descending_cfg(tmp_path / "nope.pt", 1), cpu_device)
    env = LeggedEnv(small_cfg(1), cpu_device)
    wrong = make_actor(env.get_observations(), ["policy"], 6, TrainCfg())  # 6 actions instead of 8
    save_actor(wrong, tmp_path / "wrong.pt", "a1_spinal", 64, 6)
    with pytest.raises(CheckpointError, match="sizes 64/6"):
        make_descending_env(descending_cfg(tmp_path / "wrong.pt", 1), cpu_device)


def test_curriculum_terrain_has_every_type(spinal_file: Path, cpu_device: str) -> None:
    cfg = dataclasses.replace(descending_cfg(spinal_file, 10), terrain=CurriculumTerrainCfg(max_init_level=9))
    env = make_descending_env(cfg, cpu_device)
    assert set(env.terrain.types.tolist()) == set(range(5))
    for _ in range(3):
        _, rewards, _, extras = env.step(torch.zeros(10, 8))
        assert torch.isfinite(rewards).all()
    assert "Curriculum/level_gaps" in extras["log"]


def test_an_early_time_out_is_judged_over_the_time_it_ran(spinal_file: Path, cpu_device: str) -> None:
    env = make_descending_env(descending_cfg(spinal_file, num_envs=2), cpu_device)
    env.terrain.levels[:] = 3
    env.commands[:, :2] = torch.tensor([1.0, 0.0])
    env.episode_start_xy[:] = env.sim.qpos[:, 0:2] - torch.tensor([2.0, 0.0])  # both walked 2 m ...
    env.episode_length_buf[:] = env.max_episode_length  # at its time-out, started at a random length by rsl_rl,
    env.steps_run[:] = 300  # ... in 3 s of a 20 s episode
    everyone = torch.ones(2, dtype=torch.bool)
    env._reset_terrain(everyone, time_outs=torch.tensor([True, False]))
    # A time-out after 3 s at 1 m/s asks for 1.5 m: kept. A fall is judged over the full episode (10 m): down.
    assert env.terrain.levels.tolist() == [3, 2]


def test_curriculum_levels_survive_a_resume(spinal_file: Path, cpu_device: str, tmp_path: Path) -> None:
    from hiercpg.rl.runner import Runner
    from hiercpg.tasks import get_task

    train_cfg = get_task("a1_descending").make_train_cfg().to_rsl_rl()
    env = make_descending_env(descending_cfg(spinal_file, num_envs=10), cpu_device)
    env.terrain.levels[:] = torch.arange(10) % 10
    Runner(env, train_cfg, "a1_descending", None, cpu_device).save(str(tmp_path / "model_7.pt"))

    same = make_descending_env(descending_cfg(spinal_file, num_envs=10), cpu_device)
    Runner(same, train_cfg, "a1_descending", None, cpu_device).load(str(tmp_path / "model_7.pt"))
    assert torch.equal(same.terrain.levels, env.terrain.levels)
    expected = same.terrain.bank[same.terrain.types, same.terrain.levels, same.terrain.variants]
    assert torch.equal(same.terrain.columns, expected)  # the courses follow the restored levels
    assert (same.episode_length_buf == 0).all()  # every episode restarted on its restored course

    # Another env count: each env draws a level from the saved envs of its own terrain type.
    other = make_descending_env(descending_cfg(spinal_file, num_envs=15), cpu_device)
    Runner(other, train_cfg, "a1_descending", None, cpu_device).load(str(tmp_path / "model_7.pt"))
    for t in range(5):
        saved = set(env.terrain.levels[env.terrain.types == t].tolist())
        assert set(other.terrain.levels[other.terrain.types == t].tolist()) <= saved


def test_a_policy_for_other_offset_ranges_is_refused(spinal_file: Path, cpu_device: str, tmp_path: Path) -> None:
    from hiercpg.envs.descending_env import OffsetCfg
    from hiercpg.rl.policy import load_actor

    env = make_descending_env(descending_cfg(spinal_file), cpu_device)
    actor = make_actor(env.get_observations(), ["policy"], 8, TrainCfg())
    save_actor(actor, tmp_path / "desc.pt", "a1_descending", env.num_obs, 8, env.policy_contract())
    load_actor(tmp_path / "desc.pt", env.get_observations(), ["policy"], 8, TrainCfg(), "a1_descending", "cpu",
               env.policy_contract())  # fmt: skip
    other_cfg = dataclasses.replace(descending_cfg(spinal_file), offsets=OffsetCfg(z_range=(-0.05, 0.2)))
    other = make_descending_env(other_cfg, cpu_device)
    with pytest.raises(CheckpointError, match="trained with another action_map"):
        load_actor(tmp_path / "desc.pt", other.get_observations(), ["policy"], 8, TrainCfg(), "a1_descending", "cpu",
                   other.policy_contract())  # fmt: skip


def test_a_box_pool_over_the_columns_robots_reach_steps_the_same_as_the_full_one(
    spinal_file: Path, cpu_device: str
) -> None:
    """Boxes no robot touches only cost broadphase work: the default 7 columns a side (robots touch columns 0-5
    of the window), also under the primitive box-box test, step bit for bit as
    12 columns under GJK/EPA do; 2 columns leave the front feet over the pit, which this comparison sees."""

    def trajectory(window_columns: int, native_ccd: bool) -> torch.Tensor:
        base = descending_cfg(spinal_file, 6)
        cfg = dataclasses.replace(
            base,
            terrain=CurriculumTerrainCfg(max_init_level=9, window_columns=window_columns),
            sim=dataclasses.replace(base.sim, native_ccd=native_ccd),
        )
        torch.manual_seed(0)
        env = make_descending_env(cfg, cpu_device)
        actions = torch.randn(40, 6, 8, generator=torch.Generator().manual_seed(1))
        states = []
        for step_actions in actions:
            env.step(step_actions)
            states.append(env.sim.qpos.clone())
        assert int(env.sim.data.nacon.numpy()[0]) > 0
        return torch.stack(states)

    full = trajectory(12, True)
    assert CurriculumTerrainCfg().window_columns == 7 and not descending_cfg(spinal_file).sim.native_ccd
    assert torch.equal(trajectory(7, True), full) and torch.equal(trajectory(7, False), full)
    assert not torch.equal(trajectory(2, True), full)
