"""Training stages inside one run: which configs an iteration trains with, what a stage may change, and a short
CPU run whose env and PPO switch at the stage's iteration (a resumed run entering the stage it is in)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from hiercpg.rl.config import TrainCfg, TrainStage
from hiercpg.rl.runner import Runner
from hiercpg.rl.stages import check_stages, configs_at, describe, follow_stages
from hiercpg.tasks import a1_descending, a1_descending_climb, a1_joint, a1_spinal
from tests.conftest import small_cfg

SIGMA = TrainStage(3, ("rewards.params.tracking_sigma=0.1",))
ENTROPY = TrainStage(5, ("train.algorithm.entropy_coef=0.002", "rewards.params.tracking_sigma=0.05"))


def staged(*stages: TrainStage) -> TrainCfg:
    return dataclasses.replace(a1_spinal.train_cfg(), stages=stages)


def test_an_iteration_trains_with_every_stage_it_has_reached() -> None:
    train_cfg, env_cfg = staged(SIGMA, ENTROPY), a1_spinal.env_cfg()
    values = []
    for iteration in (0, 2, 3, 4, 5, 900):
        stage_train, stage_env = configs_at(iteration, train_cfg, env_cfg)
        values.append((stage_env.rewards.params.tracking_sigma, stage_train.algorithm.entropy_coef))
    assert values == [(0.25, 0.01)] * 2 + [(0.1, 0.01)] * 2 + [(0.05, 0.002)] * 2
    assert env_cfg.rewards.params.tracking_sigma == 0.25  # the configs given are never changed
    assert describe(train_cfg.stages, 2) == "stage 1 (the configs as given)"
    assert describe(train_cfg.stages, 4) == "stage 2 (rewards.params.tracking_sigma=0.1)"


@pytest.mark.parametrize(
    ("stages", "message"),
    [
        ((TrainStage(3, ("sim.solver_iterations=2",)),), "not a field a stage can change"),
        ((TrainStage(3, ("train.max_iterations=9",)),), "not a field a stage can change"),
        ((TrainStage(3, ("rewards.params.tracking_sigma=fast",)),), "holds float"),
        ((TrainStage(3, ("rewards.params.no_such=1",)),), "no config field 'no_such'"),
        ((ENTROPY, SIGMA), "training stage 3 starts at iteration 3"),
        ((TrainStage(0, ("rewards.params.tracking_sigma=0.1",)),), "after iteration 0"),
    ],
)
def test_a_stage_that_cannot_apply_is_refused_with_one_line(stages: tuple[TrainStage, ...], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        check_stages(staged(*stages), a1_spinal.env_cfg())


def test_the_phase_2_recipe_is_one_run_of_two_stages() -> None:
    train_cfg, env_cfg = a1_descending.train_cfg(), a1_descending.env_cfg()
    check_stages(train_cfg, env_cfg)
    values = []
    for iteration in (699, 700):
        stage_train, stage_env = configs_at(iteration, train_cfg, env_cfg)
        values.append((stage_env.rewards.params.tracking_sigma, stage_train.algorithm.entropy_coef))
    assert values == [(0.25, 0.01), (0.1, 0.001)]
    assert train_cfg.max_iterations > 700
    assert a1_descending_climb.train_cfg().stages == () == a1_joint.train_cfg().stages  # trained in one stage


def _runner(tmp_path: Path, train_cfg: TrainCfg, num_envs: int = 4) -> Runner:
    env = a1_spinal.ENV_CLASS(small_cfg(num_envs), "cpu")
    return Runner(env, train_cfg.to_rsl_rl(), "a1_spinal", str(tmp_path), "cpu")


def test_a_run_switches_its_env_and_ppo_at_the_stage_and_a_resumed_one_starts_in_it(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    train_cfg = dataclasses.replace(staged(TrainStage(2, ENTROPY.overrides)), num_steps_per_env=4, save_interval=1)
    runner = _runner(tmp_path / "first", train_cfg)
    seen = []
    runner.logger.after_log.append(
        lambda logged: seen.append((logged["it"], runner.env.rewards.params.tracking_sigma, runner.alg.entropy_coef))
    )
    follow_stages(runner, train_cfg, runner.env.cfg)
    runner.learn(num_learning_iterations=3)
    # the stage's hook runs after an iteration's log, before the next: iteration 2 trains in stage 2
    assert seen == [(0, 0.25, 0.01), (1, 0.25, 0.01), (2, 0.05, 0.002)]
    assert runner.env.cfg.rewards.params.tracking_sigma == 0.05
    out = capsys.readouterr().out
    assert "iteration 0 trains in stage 1" in out and "iteration 2 trains in stage 2 (train.algorithm" in out

    resumed = _runner(tmp_path / "resumed", train_cfg)
    resumed.load(str(tmp_path / "first" / "model_2.pt"))
    follow_stages(resumed, train_cfg, resumed.env.cfg)
    assert resumed.current_learning_iteration == 3
    assert (resumed.env.rewards.params.tracking_sigma, resumed.alg.entropy_coef) == (0.05, 0.002)


@pytest.mark.gpu
def test_the_recipes_stage_switch_runs_inside_a_captured_run_on_a_gpu(tmp_path: Path) -> None:
    """a1_descending at its own env count (16384) crossing its stage start at 700 with the env step and the PPO
    update captured: re-capturing the rewards there crashed the process (a segfault); now the switch copies the
    reward parameters in place and only the PPO update is captured again."""
    import torch

    from tests.test_train import run_train

    common = ("--task", "a1_descending", "--device", "cuda", "--headless", "--log_root", str(tmp_path))
    first = run_train(*common, "--max_iterations", "1", "--run_name", "first")
    assert first.returncode == 0, first.stderr[-2000:]
    (checkpoint,) = tmp_path.glob("a1_descending/*_first/model_0.pt")
    data = torch.load(checkpoint, weights_only=False)
    data["iter"] = 698  # as if stopped two iterations before the stage
    torch.save(data, checkpoint)
    resumed = run_train(*common, "--resume", "--load_run", checkpoint.parent.name, "--max_iterations", "3")
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert "iteration 699 trains in stage 1" in resumed.stdout
    assert "iteration 700 trains in stage 2" in resumed.stdout and "Learning iteration 701" in resumed.stdout
    assert "capture" not in resumed.stderr  # no capture fell back to eager
