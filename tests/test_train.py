"""train.py end to end on the CPU: a 2-iteration run, resume, and one-line errors for bad input."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from hiercpg import ROOT_DIR


def run_train(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(ROOT_DIR / "train.py"), *args], capture_output=True, text=True, cwd=ROOT_DIR, timeout=600
    )


@pytest.fixture(scope="module")
def first_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.CompletedProcess]:
    root = tmp_path_factory.mktemp("logs")
    result = run_train(
        "--task",
        "a1_spinal",
        "--num_envs",
        "8",
        "--max_iterations",
        "2",
        "--device",
        "cpu",
        "--log_root",
        str(root),
        "--seed",
        "3",
        "--run_name",
        "first",
    )
    return root, result


def test_two_iterations_train_and_write_a_run(first_run: tuple[Path, subprocess.CompletedProcess]) -> None:
    root, result = first_run
    assert result.returncode == 0, result.stderr[-2000:]
    assert "Learning iteration 1/2" in result.stdout
    assert "device=cpu" in result.stdout and "num_envs=8" in result.stdout
    assert "hiercpg: final checkpoint" in result.stdout and "model_1.pt" in result.stdout
    assert "watch it: python play.py --task a1_spinal --load_run" in result.stdout
    (run,) = list((root / "a1_spinal").iterdir())
    names = {p.name for p in run.iterdir()}
    assert {"config.json", "model_0.pt", "model_1.pt"} <= names
    assert any(n.startswith("events.out.tfevents") for n in names)
    config = json.loads((run / "config.json").read_text())
    assert config["task"] == "a1_spinal" and config["env"]["num_envs"] == 8 and config["train"]["seed"] == 3
    assert config["env"]["rewards"]["terms"][0]["function"].endswith("linear_velocity")


def test_resume_continues_the_iteration_count(first_run: tuple[Path, subprocess.CompletedProcess]) -> None:
    root, _ = first_run
    result = run_train(
        *("--num_envs", "8", "--max_iterations", "1", "--device", "cpu", "--log_root", str(root), "--resume"),
        *("--entropy_coef", "0.002"),
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "at iteration 2" in result.stdout and "Learning iteration 2/3" in result.stdout
    runs = sorted((root / "a1_spinal").iterdir())
    assert len(runs) == 2  # a new run folder; the first run is untouched
    assert all(run.name.endswith("_first") for run in runs)  # the resumed run keeps the first one's name
    assert (runs[-1] / "model_2.pt").exists() and not (runs[0] / "model_2.pt").exists()
    entropy = [json.loads((run / "config.json").read_text())["train"]["algorithm"]["entropy_coef"] for run in runs]
    assert entropy == [0.01, 0.002]  # the flag changes the resumed run's PPO, not the task's default
    assert "seed=3" in result.stdout  # the first run's seed (--seed 3), not the task's default
    assert json.loads((runs[-1] / "config.json").read_text())["train"]["seed"] == 3


def test_resume_without_max_iterations_ends_where_one_launch_would(
    first_run: tuple[Path, subprocess.CompletedProcess], tmp_path: Path
) -> None:
    root, _ = first_run
    first = next(run for run in sorted((root / "a1_spinal").iterdir()) if (run / "model_1.pt").exists())
    shutil.copytree(first, tmp_path / "a1_spinal" / first.name)  # the first run, stopped after iteration 1
    common = ("--num_envs", "8", "--device", "cpu", "--log_root", str(tmp_path), "--resume", "--load_run", first.name)
    result = run_train(*common, "train.cpu_max_iterations=4")
    assert result.returncode == 0, result.stderr[-2000:]
    assert "max_iterations=2" in result.stdout and "Learning iteration 3/4" in result.stdout
    done = run_train(*common, "--checkpoint", "1", "train.cpu_max_iterations=2")
    assert done.returncode == 2
    assert done.stderr.strip() == (
        "error: the resumed run is at iteration 2, past the recipe's 2; --max_iterations N trains N more"
    )


def test_critic_checkpoint_starts_the_value_function_from_another_run(
    first_run: tuple[Path, subprocess.CompletedProcess], tmp_path: Path
) -> None:
    root, _ = first_run
    (first,) = sorted((root / "a1_spinal").iterdir())[:1]
    source = first / "model_1.pt"
    result = run_train(
        *("--num_envs", "8", "--max_iterations", "1", "--device", "cpu", "--log_root", str(tmp_path)),
        *("--critic_checkpoint", str(source), "--solver_iterations", "2"),
        *("--randomize_delay_ms", "30", "--randomize_delay_groups", "imu"),
        *("--randomize_delay_undelayed_share", "0.5"),
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert f"critic started from {source}" in result.stdout
    (run,) = (tmp_path / "a1_spinal").iterdir()
    env = json.loads((run / "config.json").read_text())["env"]
    assert env["sim"]["solver_iterations"] == 2  # the flags reach the run's config
    assert env["delay"]["groups"] == ["imu"] and env["delay"]["max_steps"] == 3
    assert env["delay"]["undelayed_share"] == 0.5

    def count(path: Path) -> float:
        return float(torch.load(path, weights_only=True)["critic_state_dict"]["obs_normalizer.count"])

    # The normaliser went on counting from the source's samples: one iteration of 8 envs x 24 steps more.
    (warm,) = (tmp_path / "a1_spinal").glob("*/model_0.pt")
    assert count(warm) == count(source) + 8 * 24

    # An exported actor says how it was trained beyond the recipe: its run, seed and delay randomisation.
    from hiercpg.export import export
    from hiercpg.rl.runner import policy_training

    actor_file = tmp_path / "actor.pt"
    export("a1_spinal", warm, tmp_path / "exported", actor_out=actor_file)
    training = torch.load(actor_file, weights_only=True)["infos"]["training"]
    assert training["run"] == run.name and training["checkpoint"] == "model_0.pt" and training["went_on_from"] is None
    assert training["delay"]["max_steps"] == 3 and training["delay"]["groups"] == ["imu"]
    assert policy_training(actor_file) == training == policy_training(warm)
    assert policy_training(source) is not None and policy_training(source)["delay"] is None  # trained undelayed


def test_a_run_goes_on_from_its_exported_actor_and_critic(
    first_run: tuple[Path, subprocess.CompletedProcess], tmp_path: Path
) -> None:
    """A run on a fresh machine once the run folder is gone: export both networks, start from the files."""
    from hiercpg.export import export

    root, _ = first_run
    source = sorted((root / "a1_spinal").iterdir())[0] / "model_1.pt"
    actor_file, critic_file = tmp_path / "actor.pt", tmp_path / "critic.pt"
    export("a1_spinal", source, tmp_path / "exported", actor_out=actor_file, critic_out=critic_file)
    logs = tmp_path / "logs"
    result = run_train(
        *("--num_envs", "8", "--max_iterations", "1", "--device", "cpu", "--log_root", str(logs)),
        *("--actor_checkpoint", str(actor_file), "--critic_checkpoint", str(critic_file)),
    )
    assert result.returncode == 0, result.stderr[-2000:]
    # A trained critic still gets a new optimiser: the actor is held for its first two updates.
    assert "only the critic learns in the first 2 iterations" in result.stdout
    (model,) = (logs / "a1_spinal").glob("*/model_0.pt")
    saved, trained = torch.load(source, weights_only=True), torch.load(model, weights_only=True)
    held = trained["actor_state_dict"]
    assert all(torch.equal(held[k], v) for k, v in saved["actor_state_dict"].items() if "normalizer" not in k)
    for net in ("actor_state_dict", "critic_state_dict"):  # both normalisers went on counting
        count = saved[net]["obs_normalizer.count"] + 8 * 24
        assert trained[net]["obs_normalizer.count"] == count


def test_curriculum_checkpoint_starts_the_terrain_levels_where_the_exported_run_left_them(tmp_path: Path) -> None:
    """A fresh run draws levels 0..max_init_level (4); one that goes on from a critic file of a run whose robots
    had reached row 7 starts there (and a flat task refuses the flag)."""
    from hiercpg.export import export

    small = ("--task", "a1_descending_climb", "--num_envs", "8", "--max_iterations", "1", "--device", "cpu")
    first = run_train(*small, "--log_root", str(tmp_path / "first"))
    assert first.returncode == 0, first.stderr[-2000:]
    (source,) = (tmp_path / "first" / "a1_descending_climb").glob("*/model_0.pt")
    data = torch.load(source, weights_only=True)
    assert data["env_state"]["terrain_levels"].max() <= 5  # drawn in 0..4, one iteration moves a level by 1
    data["env_state"]["terrain_levels"].fill_(7)  # as if the run had climbed on
    torch.save(data, source)
    critic_file = tmp_path / "critic.pt"
    export("a1_descending_climb", source, tmp_path / "exported", critic_out=critic_file)
    result = run_train(
        *small, "--log_root", str(tmp_path / "next"),
        *("--critic_checkpoint", str(critic_file), "--curriculum_checkpoint", str(critic_file)),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    assert f"curriculum levels from {critic_file} (mean row 7.00)" in result.stdout
    (model,) = (tmp_path / "next" / "a1_descending_climb").glob("*/model_0.pt")
    assert torch.load(model, weights_only=True)["env_state"]["terrain_levels"].min() >= 6
    # --actor_out and --critic_out of one path: one policy file holds the actor, the critic and the levels.
    from hiercpg.rl.checkpoints import critic_state, curriculum_state, load_safe

    policy_file = tmp_path / "policy.pt"
    export("a1_descending_climb", source, tmp_path / "exported", actor_out=policy_file, critic_out=policy_file)
    assert load_safe(policy_file)["infos"]["task"] == "a1_descending_climb"
    assert torch.equal(critic_state(policy_file)["mlp.0.weight"], data["critic_state_dict"]["mlp.0.weight"])
    assert curriculum_state(policy_file)["terrain_levels"].min() == 7
    flat = run_train("--curriculum_checkpoint", str(critic_file), "--device", "cpu", "--log_root", str(tmp_path))
    assert flat.returncode == 2 and "task 'a1_spinal' has no terrain curriculum" in flat.stderr


def test_critic_checkpoint_without_a_critic_is_one_line(tmp_path: Path) -> None:
    actor_only = ROOT_DIR / "resources" / "policies" / "a1_spinal.pt"
    result = run_train("--critic_checkpoint", str(actor_only), "--device", "cpu", "--log_root", str(tmp_path))
    assert result.returncode == 2 and "holds no critic" in result.stderr and "Traceback" not in result.stderr
    assert not tmp_path.exists() or not any(tmp_path.iterdir())  # refused before a run folder was made


def test_widen_obs_starts_a_task_of_more_observations_from_a_narrower_actor(tmp_path: Path) -> None:
    # a1_spinal's actor with its last 4 inputs cut off stands for a policy of a task with 4 observations fewer
    data = torch.load(ROOT_DIR / "resources" / "policies" / "a1_spinal.pt", weights_only=True)
    narrow = {
        k: v[..., :60] if k.startswith("obs_normalizer._") or k == "mlp.0.weight" else v
        for k, v in data["actor_state_dict"].items()
    }
    source = tmp_path / "narrow.pt"
    torch.save({"actor_state_dict": narrow, "infos": {**data["infos"], "num_obs": 60}}, source)
    common = ("--num_envs", "4", "--max_iterations", "1", "--device", "cpu", "--actor_checkpoint", str(source))
    refused = run_train(*common, "--log_root", str(tmp_path / "refused"))
    assert refused.returncode == 2 and "sizes 60/8; task 'a1_spinal' needs 64/8" in refused.stderr
    result = run_train(*common, "--widen_obs", "--critic_warmup", "1", "--log_root", str(tmp_path / "logs"))
    assert result.returncode == 0, result.stderr[-2000:]
    (run,) = (tmp_path / "logs" / "a1_spinal").iterdir()
    held = torch.load(run / "model_0.pt", weights_only=True)["actor_state_dict"]  # after the held update
    assert torch.equal(held["mlp.0.weight"][:, :60], narrow["mlp.0.weight"])
    assert not held["mlp.0.weight"][:, 60:].any()
    assert json.loads((run / "config.json").read_text())["start"]["widen_obs"] is True


def test_actor_checkpoint_starts_the_actor_and_holds_it_while_the_critic_warms_up(tmp_path: Path) -> None:
    source = ROOT_DIR / "resources" / "policies" / "a1_spinal.pt"
    result = run_train(
        *("--num_envs", "8", "--max_iterations", "2", "--device", "cpu", "--log_root", str(tmp_path)),
        *("--actor_checkpoint", str(source), "--critic_warmup", "1"),
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert f"actor started from {source}" in result.stdout and "first 1 iterations" in result.stdout
    weights = torch.load(source, weights_only=True)["actor_state_dict"]
    (run,) = (tmp_path / "a1_spinal").iterdir()

    def actor(name: str) -> dict[str, torch.Tensor]:
        return torch.load(run / name, weights_only=True)["actor_state_dict"]

    start = json.loads((run / "config.json").read_text())["start"]
    assert start["actor_checkpoint"] == str(source) and start["critic_warmup"] == 1
    held, trained = actor("model_0.pt"), actor("model_1.pt")  # after the held update, after a free one
    for key in ("mlp.0.weight", "mlp.6.bias", "distribution.std_param"):
        assert torch.equal(held[key], weights[key])
        assert not torch.equal(trained[key], weights[key])
    assert held["obs_normalizer.count"] > weights["obs_normalizer.count"]  # the normaliser kept counting


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["--task", "a1_nope"],
            "unknown task 'a1_nope'; known tasks: a1_descending, a1_descending_climb, a1_joint, a1_spinal, "
            "a1_spinal_robust",
        ),
        (["--compile_env_step", "yes"], "compile_env_step must be one of ('off', 'cuda', 'always') (got 'yes')"),
        (["--num_envs", "0"], "must be at least 1"),
        (["--bogus_flag"], "unrecognized arguments: --bogus_flag"),
        (["--resume", "--checkpoint", "/nonexistent/model_5.pt"], "does not exist"),
        (["--device", "tpu"], "unknown device"),
        (["--task", "a1_descending", "--spinal_checkpoint", "/nonexistent/a1_spinal.pt"], "does not exist"),
        (["--spinal_checkpoint", "x.pt"], "applies to hierarchical tasks"),
        (["--randomize_delay_ms", "25"], "positive multiple of 10 ms (got 25)"),
        (["--randomize_delay_undelayed_share", "0.5"], "applies with --randomize_delay_ms"),
        (
            ["--randomize_delay_ms", "30", "--randomize_delay_undelayed_share", "1"],
            "the undelayed share of episodes must be in [0, 1) (got 1.0)",
        ),
        (["--resume", "--critic_checkpoint", "x.pt"], "a resumed run brings its own critic"),
        (["--resume", "--actor_checkpoint", "x.pt"], "a resumed run brings its own actor"),
        (["--resume", "--curriculum_checkpoint", "x.pt"], "a resumed run brings its own curriculum"),
        (
            ["--task", "a1_descending_climb", "--curriculum_checkpoint", "resources/policies/a1_descending_climb.pt"],
            "holds no curriculum levels",
        ),
        (["--critic_warmup", "-1"], "--critic_warmup must be 0 or more (got -1)"),
        (["--widen_obs"], "--widen_obs applies to --actor_checkpoint and --critic_checkpoint"),
        (["--actor_checkpoint", "resources/policies/a1_descending_climb.pt"], "is for task 'a1_descending_climb'"),
        (["--randomize_delay_policy", "legs"], "invalid choice: 'legs'"),
        (["--randomize_delay_groups", "gps"], "invalid choice: 'gps'"),
        (["--capture_env_step", "maybe"], "invalid choice: 'maybe'"),
        (["--ppo", "hiercpg.rl.ppo:Nope"], "PPO class 'hiercpg.rl.ppo:Nope' cannot be found"),
        (["--ppo", "torch:nn"], "'torch:nn' is not a PPO class"),
        (["--entropy_coef", "-0.1"], "must be a finite number of 0 or more (got -0.1)"),
    ],
)
def test_bad_input_is_one_line_and_exit_code_2(tmp_path: Path, args: list[str], message: str) -> None:
    result = run_train(*args, "--log_root", str(tmp_path / "logs"))
    assert result.returncode == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and message in errors[0], result.stderr
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "logs").exists()


def test_resume_from_another_tasks_checkpoint_is_refused(tmp_path: Path) -> None:
    foreign = tmp_path / "model_9.pt"
    weights = {"mlp.0.weight": torch.zeros(512, 318), "mlp.6.weight": torch.zeros(8, 128)}
    torch.save({"actor_state_dict": weights, "infos": {"task": "a1_descending"}}, foreign)
    result = run_train("--resume", "--checkpoint", str(foreign), "--log_root", str(tmp_path / "logs"))
    assert result.returncode == 2
    assert "is for task 'a1_descending', not 'a1_spinal'" in result.stderr
    assert not (tmp_path / "logs").exists()


def test_sigterm_saves_a_checkpoint_before_exiting(tmp_path: Path) -> None:
    import signal

    command = [sys.executable, str(ROOT_DIR / "train.py"), "--num_envs", "4", "--max_iterations", "1000"]
    command += ["--device", "cpu", "--log_root", str(tmp_path)]
    process = subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=ROOT_DIR,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    output = []
    for line in process.stdout:  # type: ignore[union-attr]
        output.append(line)
        if "first iteration finished" in line:
            process.send_signal(signal.SIGTERM)
            break
    rest, _ = process.communicate(timeout=300)
    text = "".join(output) + rest
    assert process.returncode == 0, text[-2000:]
    assert "hiercpg: interrupted; saved" in text and "--resume --load_run" in text
    (run,) = list((tmp_path / "a1_spinal").iterdir())
    assert any(p.name.startswith("model_") for p in run.iterdir())


def test_phase_3_trains_both_heads_and_its_checkpoint_exports_as_a_hierarchy(tmp_path: Path) -> None:
    root = tmp_path / "logs"
    result = run_train("--task", "a1_joint", "--num_envs", "8", "--max_iterations", "1", "--log_root", str(root))
    assert result.returncode == 0, result.stderr[-2000:]
    (checkpoint,) = (root / "a1_joint").glob("*/model_0.pt")
    state = torch.load(checkpoint, weights_only=True)["actor_state_dict"]
    anchor, weight = state["spinal_anchor_0_weight"], state["mlp.spinal.0.weight"]
    assert anchor.shape == weight.shape and not torch.equal(anchor, weight)  # trained, and anchored to phase 1
    from hiercpg.export import export

    out = export("a1_joint", checkpoint, tmp_path / "exported")
    assert {"controller.pt", "weights.pt", "metadata.json"} <= {p.name for p in out.iterdir()}


@pytest.mark.gpu
def test_phase_3_trains_with_the_graphed_update_on_a_gpu(tmp_path: Path) -> None:
    """The default PPO captures its minibatch step in the second update: with phase 3's trust-region hooks
    on the spinal head's gradients too (the hooks run inside the captured backward pass)."""
    root = tmp_path / "logs"
    flags = ("--num_envs", "64", "--max_iterations", "4", "--device", "cuda", "--log_root", str(root))
    result = run_train("--task", "a1_joint", *flags)
    assert result.returncode == 0, result.stderr[-2000:]
    (run,) = (root / "a1_joint").iterdir()
    assert json.loads((run / "config.json").read_text())["train"]["algorithm"]["class_name"].endswith("GraphedPPO")
    state = torch.load(run / "model_3.pt", weights_only=True)["actor_state_dict"]
    anchor, weight = state["spinal_anchor_0_weight"], state["mlp.spinal.0.weight"]
    assert torch.isfinite(weight).all() and not torch.equal(anchor, weight)
