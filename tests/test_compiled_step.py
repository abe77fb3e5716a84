"""The compiled env step (SimulationCfg.compile_env_step) against the plain term functions it fuses.

torch.compile runs on warp's CPU device here too (inductor's C++ backend), so CI checks the fused path
that the GPU uses; the term functions stay the reference.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator

import pytest
import torch
import torch._inductor.config as inductor_config

from hiercpg.envs.observations import ObservationLayout
from hiercpg.envs.rewards import RewardParams, RewardTable
from hiercpg.envs.state import RobotState
from hiercpg.sim import SimulationCfg
from hiercpg.tasks import get_task
from hiercpg.tasks.a1_descending import DESCENDING_REWARDS, DESCENDING_TERMS
from tests.conftest import small_cfg


def _random_state(n: int, generator: torch.Generator) -> RobotState:
    def rand(*shape: int) -> torch.Tensor:
        return torch.randn(*shape, generator=generator)

    quat = torch.nn.functional.normalize(rand(n, 4), dim=1)
    return RobotState(
        base_pos_w=rand(n, 3),
        base_quat_w=quat,
        base_lin_vel_b=rand(n, 3),
        base_ang_vel_b=rand(n, 3),
        projected_gravity_b=torch.nn.functional.normalize(rand(n, 3), dim=1),
        base_euler=rand(n, 3),
        base_displacement_b=0.01 * rand(n, 3),
        joint_pos=rand(n, 12),
        joint_vel=rand(n, 12),
        default_joint_pos=rand(12),
        foot_forces_w=50.0 * rand(n, 4, 3),
        foot_contact=rand(n, 4) > 0,
        trunk_contact=rand(n) > 0,
        power=rand(n).abs() * 100.0,
        commands=rand(n, 3),
        cpg_r=rand(n, 4),
        cpg_r_dot=rand(n, 4),
        cpg_theta=rand(n, 4),
        cpg_theta_dot=rand(n, 4),
        spinal_action=rand(n, 8).clamp(-1, 1),
        descending_action=rand(n, 8).clamp(-1, 1),
        height_map=0.3 * rand(n, 187),
        dt=0.01,
    )


def test_compiled_observation_and_reward_terms_match_the_functions_on_random_states() -> None:
    generator = torch.Generator().manual_seed(0)
    states = [_random_state(64, generator) for _ in range(3)]
    layout = ObservationLayout(DESCENDING_TERMS, states[0])
    tables = [RewardTable(DESCENDING_REWARDS, RewardParams(), False, 0.01, 64, "cpu") for _ in range(2)]
    compiled_obs, compiled_rewards = torch.compile(layout.compute), torch.compile(tables[1].compute)
    for state in states:  # the same compiled code on new values (no recompiling per state)
        assert torch.allclose(compiled_obs(state), layout.compute(state), atol=1e-5, rtol=1e-5)
        assert torch.allclose(compiled_rewards(state), tables[0].compute(state), atol=1e-5, rtol=1e-5)
    for name, sums in tables[0].episode_sums.items():  # the in-place episode sums too
        assert torch.allclose(tables[1].episode_sums[name], sums, atol=1e-5), name


def test_compiled_rewards_follow_new_parameters_without_recompiling() -> None:
    """A training stage sets new reward parameters on a running env (LeggedEnv.set_reward_params): the compiled
    (and, on a GPU, captured) reward code must use them as it is, neither keeping the old values nor needing a
    rebuild (a recompile and re-capture mid-run crashed at 16384 envs on the GPU)."""
    state = _random_state(64, torch.Generator().manual_seed(1))
    table = RewardTable(DESCENDING_REWARDS, RewardParams(), False, 0.01, 64, "cpu")
    compiles = []

    def counting_backend(graph_module, example_inputs):
        compiles.append(graph_module)
        return graph_module.forward

    compiled = torch.compile(table.compute, backend=counting_backend)
    before = compiled(state)
    table.params = RewardParams(tracking_sigma=0.1, max_contact_force=90.0)
    after = compiled(state)
    reference = RewardTable(DESCENDING_REWARDS, table.params, False, 0.01, 64, "cpu")
    assert torch.allclose(after, reference.compute(state), atol=1e-5, rtol=1e-5)
    assert not torch.allclose(after, before, atol=1e-3)
    assert len(compiles) == 1
    assert table.params == RewardParams(tracking_sigma=0.1, max_contact_force=90.0)


@pytest.fixture
def same_random_numbers() -> Iterator[None]:
    """Compiled code draws from torch's generator as eager code does (inductor has its own by default)."""
    with inductor_config.patch(fallback_random=True):  # the config's own patch: restored exactly afterwards
        yield


def _flat_env(compile_mode: str):
    from hiercpg.envs.legged_env import LeggedEnv

    torch.manual_seed(3)
    cfg = small_cfg(4, sim=dataclasses.replace(SimulationCfg(), compile_env_step=compile_mode))
    return LeggedEnv(cfg, "cpu")


def _climbing_env(compile_mode: str):
    """The phase-2 task: curriculum terrain, height map, and the frozen spinal actor inside `_pre_physics`."""
    task = get_task("a1_descending")
    cfg = task.make_env_cfg()
    torch.manual_seed(3)
    sim = dataclasses.replace(cfg.sim, compile_env_step=compile_mode)
    return task.make_env(dataclasses.replace(cfg, num_envs=4, sim=sim), "cpu")


@pytest.mark.parametrize("make_env", [_flat_env, _climbing_env], ids=["flat", "climbing"])
def test_compiled_env_step_matches_the_eager_step(make_env: Callable, same_random_numbers: None) -> None:
    eager, compiled = make_env("off"), make_env("always")
    actions = torch.randn(12, 4, eager.num_actions, generator=torch.Generator().manual_seed(1))
    for step, action in enumerate(actions):
        results = []
        for env in (eager, compiled):
            torch.manual_seed(100 + step)  # both envs draw the same noise, resets and commands
            obs, rewards, dones, extras = env.step(action)
            results.append((obs["policy"], obs["critic"], rewards, dones, extras["log"]))
        (obs_e, critic_e, rew_e, done_e, log_e), (obs_c, critic_c, rew_c, done_c, log_c) = results
        # Fused kernels sum in another order: float32 round-off, amplified a little by the physics.
        assert torch.equal(done_e, done_c), step
        assert torch.allclose(obs_c, obs_e, atol=1e-4), step
        assert torch.allclose(critic_c, critic_e, atol=1e-4), step
        assert torch.allclose(rew_c, rew_e, atol=1e-5), step
        assert log_e.keys() == log_c.keys()
    # The robots stood on (not a trivially equal state): trunk height above the ground under it, flat or not.
    base_w = compiled.state.base_pos_w
    assert (base_w[:, 2] - compiled.terrain.heights(base_w[:, :2])).min() > 0.15
    # No block fell back to eager code.
    blocks = (compiled._pre_physics_graph, compiled._post_physics_graph, compiled._post_reset_graph)
    assert all(block.compiled for block in blocks), [block.name for block in blocks if not block.compiled]


def test_an_unknown_compile_mode_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="compile_env_step must be one of"):
        SimulationCfg(compile_env_step="yes")
