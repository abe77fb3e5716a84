"""The benchmark runs end to end on the CPU and reports each row it promises (figures come from a GPU)."""

from __future__ import annotations

import pytest

from hiercpg import bench


def test_the_bench_prints_raw_physics_env_and_train_rows(monkeypatch, capsys) -> None:
    import mujoco

    seen = []
    measured = bench.bench_env

    def env_row_noting_the_engine(env, steps):
        seen.append((env.terrain.cfg.window_columns, env.sim.model.opt.disableflags))
        return measured(env, steps)

    monkeypatch.setattr(bench, "bench_env", env_row_noting_the_engine)
    flags = ["--num_envs", "4", "--steps", "2", "--train_iterations", "1", "--nconmax", "30", "--njmax", "100"]
    flags += ["--solver_iterations", "2", "--native_ccd", "on", "--window_columns", "5"]
    rows = bench.main(["--task", "a1_descending_climb", *flags])
    kinds = [row["row"] for row in rows]
    assert kinds == ["raw_flat", "raw_terrain", "physics", "env", "physics_in_env", "train", "train", "train"]
    assert all(row["policy_steps_per_s"] > 0 for row in rows)
    env, loaded, trains = rows[3], rows[4], rows[5:]
    assert env["variant"] == "eager" and env["ratio_to_raw"] > 0
    # The physics inside the env's steps is timed apart from them: a share of the step, not all of it.
    assert env["ratio_to_physics_in_env"] == round(env["policy_steps_per_s"] / loaded["policy_steps_per_s"], 3)
    ours = ["hiercpg.rl.ppo:GraphedPPO", "hiercpg.rl.ppo:SyncFreePPO"]
    assert [row["ppo"] for row in trains] == [*ours, "PPO"]  # ours and rsl_rl's update
    assert all(row["collect_s"] > 0 and row["learn_s"] > 0 for row in trains)
    assert rows[1]["contacts"] > 0  # the robots stand on their courses' boxes, not in the pit
    assert rows[1]["broadphase_pairs"] > 0  # the feet on the boxes: pairs the pool holds beside the contacts
    # The buffer flags size every row's engine, the raw baselines' too (they set the engine's launch sizes).
    assert {(row["nconmax"], row["njmax"]) for row in rows} == {(30, 100)}
    # The cap is written under its own name; "solver_iterations" stays the measured mean, within the cap.
    assert {row["solver_iterations_cap"] for row in rows} == {2}
    assert 1.0 <= env["solver_iterations"] <= env["solver_iterations_most"] <= 2
    # The engine and terrain flags reach the env and are written into every row ("on": the climbing task's
    # default is the primitive box-box test, NATIVECCD disabled).
    native_ccd_off = mujoco.mjtDisableBit.mjDSBL_NATIVECCD
    assert [(columns, bool(disabled & native_ccd_off)) for columns, disabled in seen] == [(5, False)]
    assert {(row["native_ccd"], row["window_columns"]) for row in rows} == {(True, 5)}
    lines = capsys.readouterr().out.splitlines()
    # stdout holds the rows and nothing else (rsl_rl's model summaries and warp's messages go to stderr),
    # so `--json > rows.jsonl` is one JSON object per line.
    assert [line for line in lines if " | row=" not in line] == [] and len(lines) == len(rows)
    assert "row=raw_terrain" in lines[1]


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--ppo", "hiercpg.rl.ppo:Nope"], "PPO class 'hiercpg.rl.ppo:Nope' cannot be found"),
        (["--window_columns", "6"], "--window_columns: task 'a1_spinal' has no box terrain"),
    ],
)
def test_a_bad_ppo_class_or_a_flag_the_task_lacks_is_one_line_before_any_row(flags, message, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        bench.main(["--num_envs", "4", "--steps", "2", *flags])
    assert exit_info.value.code == 2
    captured = capsys.readouterr()
    assert message in captured.err and "row=" not in captured.out


def test_a_variant_that_raises_gives_an_error_row_and_the_next_variant_still_runs(monkeypatch, capsys) -> None:
    measured = bench.bench_env

    def env_row_failing_when_captured(env, steps):
        if env.cfg.sim.capture_env_step:  # stands in for the compiled climbing step's error on CUDA
            raise RuntimeError("state INTERNAL ASSERT FAILED\nmore lines")
        return measured(env, steps)

    monkeypatch.setattr(bench, "bench_env", env_row_failing_when_captured)
    flags = ["--num_envs", "4", "--steps", "2", "--train_iterations", "1", "--ppo", "PPO", "--json"]
    rows = bench.main([*flags, "--variants", "captured", "eager"])
    assert [(row["row"], row.get("variant")) for row in rows] == [
        ("raw_flat", None),
        ("physics", None),
        ("env", "captured"),
        ("env", "eager"),
        ("physics_in_env", "eager"),
        ("train", "eager"),
    ]
    assert rows[2]["error"] == "RuntimeError: state INTERNAL ASSERT FAILED" and "policy_steps_per_s" not in rows[2]
    assert "bench variant 'captured' failed at 4 envs: RuntimeError" in capsys.readouterr().err


def test_inductor_options_hold_while_the_rows_are_measured_and_are_written_into_them(monkeypatch) -> None:
    import torch._inductor.config as inductor_config

    seen = []
    measured = bench.bench_env

    def env_row_noting_the_option(env, steps):
        seen.append(inductor_config.combo_kernels)
        return measured(env, steps)

    monkeypatch.setattr(bench, "bench_env", env_row_noting_the_option)
    flags = ["--num_envs", "4", "--steps", "2", "--train_iterations", "1", "--ppo", "PPO"]
    rows = bench.main([*flags, "--inductor", "combo_kernels=True", "max_fusion_size=32"])
    assert seen == [True] and inductor_config.combo_kernels is False  # set for the bench only
    assert rows and [row["inductor"] for row in rows] == [{"combo_kernels": True, "max_fusion_size": 32}] * len(rows)


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("no_such_option=1", "torch._inductor.config has no option 'no_such_option'"),
        ("combo_kernels", "--inductor takes KEY=VALUE (got 'combo_kernels')"),
    ],
)
def test_a_bad_inductor_option_is_one_line_before_any_row(item, message, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        bench.main(["--num_envs", "4", "--steps", "2", "--inductor", item])
    assert exit_info.value.code == 2
    captured = capsys.readouterr()
    assert message in captured.err and len(captured.err.strip().splitlines()) == 1
    assert "row=" not in captured.out
