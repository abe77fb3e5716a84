"""hiercpg.eval on the CPU: the committed spinal policy at one speed, and its one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hiercpg import eval as evaluation
from hiercpg.tasks import get_task


def test_eval_reports_tracking_and_falls_of_the_committed_policy(capsys) -> None:
    rows = evaluation.main(
        ["--num_envs", "2", "--duration", "1.5", "--warmup", "0.5", "--vx", "1.0", "--device", "cpu", "--json"]
    )
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rows == [printed]
    assert set(printed) == {"vx", "mean_vx", "abs_err", "falls", "num_envs", "seed"}
    assert printed["num_envs"] == 2 and 0 <= printed["falls"] <= 2
    if printed["falls"] < 2:  # the walking policy moves forward within a second of the command
        assert printed["mean_vx"] > 0.2


def test_eval_runs_the_engine_under_the_solver_cap_it_reports(monkeypatch, capsys) -> None:
    engine_caps = []

    def evaluate_and_read_the_solver(env, *args):
        row = original(env, *args)
        engine_caps.append(int(env.sim.model.opt.iterations))  # test_sim: the loop obeys it
        return row

    original = evaluation.evaluate_speed
    monkeypatch.setattr(evaluation, "evaluate_speed", evaluate_and_read_the_solver)
    flags = ["--num_envs", "2", "--duration", "1.0", "--warmup", "0.5", "--vx", "1.0", "--device", "cpu", "--json"]
    (row,) = evaluation.main([*flags, "--solver_iterations", "1"])
    assert row["solver_iterations_cap"] == 1 and engine_caps == [1]
    (row,) = evaluation.main(flags)
    assert "solver_iterations_cap" not in row and engine_caps[1] == 10  # the MJCF's


def test_eval_env_keeps_the_robust_robots_and_drops_the_pushes() -> None:
    base = get_task("a1_spinal_robust").make_env_cfg()
    assert base.randomization.push_interval_s  # the task pushes while it trains
    cfg = evaluation.eval_env_cfg(base, num_envs=3, vx=1.5, duration=4.0)
    assert cfg.randomization.push_interval_s is None
    assert cfg.randomization.friction_scale == base.randomization.friction_scale
    assert cfg.commands.vx_range == (1.5, 1.5) and cfg.episode_length_s > 4.0
    assert not cfg.observations.add_noise


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--checkpoint", "missing.pt"], "missing.pt"),
        (["--task", "a1_flying"], "unknown task 'a1_flying'"),
        (["--warmup", "3", "--duration", "2"], "--warmup"),
        (["--solver_iterations", "0"], "--solver_iterations"),
    ],
)
def test_eval_errors_are_one_line(args: list[str], message: str, capsys, tmp_path: Path) -> None:
    with pytest.raises(SystemExit) as exit_info:
        evaluation.main([*args, "--device", "cpu", "--num_envs", "1"])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and message in err and len(err.strip().splitlines()) == 1
