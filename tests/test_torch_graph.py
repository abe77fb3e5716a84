"""TorchGraph: eager on the CPU; on CUDA a replayed env step does what the eager step does.

The CUDA tests run on the GPU machine (`python -m pytest tests/test_torch_graph.py`); CI has no GPU.
"""

from __future__ import annotations

import dataclasses

import pytest
import torch

from hiercpg.envs.config import CommandCfg
from hiercpg.sim import SimulationCfg, TorchGraph
from tests.conftest import quiet_observations, small_cfg


def test_disabled_graph_runs_the_function_every_call() -> None:
    calls = []
    graph = TorchGraph(lambda: calls.append(1) or len(calls), enabled=False)
    assert [graph() for _ in range(3)] == [1, 2, 3]
    assert not graph.captured


@pytest.mark.gpu
def test_replay_repeats_the_in_place_work_and_rewrites_its_outputs() -> None:
    torch.cuda.set_stream(torch.cuda.Stream())  # capture needs a stream other than the legacy default
    counter = torch.zeros(3, device="cuda")

    def work() -> torch.Tensor:
        counter.add_(1.0)
        return counter * 2.0

    graph = TorchGraph(work, enabled=True)
    outputs = [graph() for _ in range(4)]
    assert graph.captured
    assert counter.tolist() == [4.0, 4.0, 4.0]
    assert outputs[-1].tolist() == [8.0, 8.0, 8.0]
    assert outputs[1] is outputs[3]  # the static output of the captured graph


def _deterministic_env(capture: bool, compile_mode: str = "off"):
    from hiercpg.envs.legged_env import LeggedEnv

    cfg = small_cfg(
        32,
        observations=quiet_observations(),
        commands=CommandCfg(vx_range=(1.0, 1.0)),
        sim=dataclasses.replace(SimulationCfg(), capture_env_step=capture, compile_env_step=compile_mode),
    )
    return LeggedEnv(cfg, "cuda")


def _gap(a: torch.Tensor, b: torch.Tensor) -> float:
    return float((a - b).abs().max())


@pytest.mark.gpu
@pytest.mark.parametrize("compile_mode", ["off", "cuda"])
def test_captured_env_step_matches_the_uncaptured_step(compile_mode: str) -> None:
    # MuJoCo Warp's contact and constraint accumulation is not bitwise deterministic on a GPU (joint
    # velocities of two runs drift by ~1e-3 within 30 steps), so the captured env is held to the spread
    # of two uncaptured envs, not to bitwise equality. Those run the same blocks, compiled with "cuda":
    # inductor's fused kernels round unlike eager torch, and contacts grow that into a gap of that size, so
    # eager references would test the compiler's rounding, not the capture; tests/test_compiled_step.py
    # holds compiled to eager.
    uncaptured, twin = _deterministic_env(False, compile_mode), _deterministic_env(False, compile_mode)
    captured = _deterministic_env(True, compile_mode)  # replayed graphs of the same blocks
    generator = torch.Generator(device="cuda").manual_seed(0)
    for _ in range(30):
        actions = torch.rand(32, 8, device="cuda", generator=generator) * 2.0 - 1.0
        (obs_u, rew_u, done_u, _), (obs_t, _, _, _) = uncaptured.step(actions), twin.step(actions)
        obs_c, rew_c, done_c, _ = captured.step(actions)
        spread = _gap(obs_t["critic"], obs_u["critic"])
        assert _gap(obs_c["critic"], obs_u["critic"]) <= 10.0 * spread + 1e-3
        assert _gap(rew_c, rew_u) <= 1e-3
        assert torch.equal(done_c, done_u)
    assert captured._post_reset_graph.captured and not uncaptured._post_reset_graph.captured

    # Tip the first 8 robots over: the replayed step must terminate and reset them like the uncaptured one.
    for env in (uncaptured, captured):
        env.sim.qpos[:8, 3:7] = torch.tensor([0.0, 1.0, 0.0, 0.0], device="cuda")
    zeros = torch.zeros(32, 8, device="cuda")
    (obs_u, _, done_u, _), (obs_c, _, done_c, _) = uncaptured.step(zeros), captured.step(zeros)
    assert done_c[:8].all() and torch.equal(done_c, done_u)
    assert (captured.episode_length_buf[:8] == 0).all()
    torch.testing.assert_close(obs_c["critic"][:8], obs_u["critic"][:8], atol=1e-4, rtol=1e-4)  # fresh stance
    # The returned observation is the one of the state after the reset, not a stale buffer.
    clip = captured.cfg.observations.clip
    fresh = captured.obs_layout.compute(captured.state).clamp(-clip, clip)
    torch.testing.assert_close(obs_c["critic"], fresh)


@pytest.mark.gpu
def test_the_rollout_step_and_its_bookkeeping_never_wait_for_the_gpu() -> None:
    from hiercpg.rl.config import TrainCfg
    from hiercpg.rl.logger import DeviceLogger

    env = _deterministic_env(True, "off")
    logger = DeviceLogger(
        log_dir=None,
        cfg=TrainCfg().to_rsl_rl(),
        env_cfg=env.cfg,
        num_envs=env.num_envs,
        is_distributed=False,
        gpu_world_size=1,
        gpu_global_rank=0,
        device="cuda",
    )
    logger.writer = object()  # rank 0: the bookkeeping runs
    actions = torch.zeros(env.num_envs, 8, device="cuda")
    for _ in range(3):  # warm-up and capture
        env.step(actions)
    torch.cuda.set_sync_debug_mode("error")  # any torch call that waits for the GPU raises
    try:
        for _ in range(5):
            _, rewards, dones, extras = env.step(actions)
            logger.process_env_step(rewards, dones, extras)
    finally:
        torch.cuda.set_sync_debug_mode("default")


def test_a_block_whose_compile_fails_warns_and_runs_uncompiled(capsys) -> None:
    def broken_backend(graph_module, example_inputs):
        raise RuntimeError("no C++ compiler here")

    counter = torch.zeros(2)

    def work() -> torch.Tensor:
        counter.add_(1.0)
        return counter * 2.0

    graph = TorchGraph(work, enabled=False, compile=True, backend=broken_backend)
    assert graph().tolist() == [2.0, 2.0] and graph().tolist() == [4.0, 4.0]  # the work done once per call
    warning = capsys.readouterr().err
    assert "torch.compile of work failed, running it uncompiled" in warning
    assert "RuntimeError: no C++ compiler here" in warning  # what the backend raised, not only that it did
