"""The task registry: names, fresh configs per call, clear errors, and a task added in one file."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from hiercpg import RESOURCES_DIR
from hiercpg.tasks import get_task, task_names


def test_builtin_tasks_and_unknown_names() -> None:
    assert {"a1_spinal", "a1_descending"} <= set(task_names())
    with pytest.raises(ValueError, match="unknown task 'a1_nope'; known tasks: "):
        get_task("a1_nope")


def test_the_registry_hands_out_fresh_frozen_configs() -> None:
    task = get_task("a1_descending")
    first, second = task.make_env_cfg(), task.make_env_cfg()
    assert first == second and first is not second
    with pytest.raises(dataclasses.FrozenInstanceError):
        first.num_envs = 3  # type: ignore[misc]


def test_a_task_in_one_file_plus_one_register_line(cpu_device: str) -> None:
    import tests.example_task as example

    task = get_task(example.NAME)
    assert task.make_env_cfg().commands.vx_range == (0.3, 0.8)
    cfg = dataclasses.replace(task.make_env_cfg(), num_envs=2)
    env = task.make_env(cfg, cpu_device)
    assert (env.commands[:, 0] >= 0.3).all() and (env.commands[:, 0] <= 0.8).all()
    obs, rewards, _, _ = env.step(torch.zeros(2, env.num_actions))
    assert obs["policy"].shape == (2, env.num_obs) and rewards.shape == (2,)
    weights = {name: weight for name, _, weight in env.rewards.terms}
    assert weights["linear_velocity"] == pytest.approx(5.0 * env.dt)


COMMITTED = sorted(p.stem for p in (RESOURCES_DIR / "policies").glob("*.pt"))


def test_resources_hold_one_policy_file_per_task_and_nothing_else() -> None:
    assert set(COMMITTED) <= set(task_names())  # each file is resources/policies/<registered task>.pt
    assert {"a1_spinal", "a1_descending_climb"} <= set(COMMITTED)
    assert [p.name for p in (RESOURCES_DIR / "policies").iterdir() if p.suffix != ".pt"] == []


@pytest.mark.parametrize("name", COMMITTED)
def test_every_committed_policy_loads_into_its_tasks_env(name: str, cpu_device: str) -> None:
    from hiercpg import committed_policy
    from hiercpg.eval import task_policy

    task = get_task(name)
    env = task.make_env(dataclasses.replace(task.make_env_cfg(), num_envs=1), cpu_device)
    actor = task_policy(task, env, str(committed_policy(name)), cpu_device)  # sizes, task and contract checked
    assert actor(env.get_observations()).shape == (1, env.num_actions)
