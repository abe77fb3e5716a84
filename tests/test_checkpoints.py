"""Checkpoints: atomic writes, refusing files that would run code, task/size checks."""

from __future__ import annotations

import os
import pickle
from pathlib import Path

import pytest
import torch

from hiercpg.rl.checkpoints import (
    CheckpointError,
    check_compatible,
    find_checkpoint,
    load_safe,
    save_atomic,
    widen_inputs,
)


class _WritesAFile:
    """Unpickling this calls os.system-like code: here, it creates a marker file."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.write_text, (self.marker, "pwned"))


def test_crafted_pickle_is_refused_and_runs_nothing(tmp_path: Path) -> None:
    marker = tmp_path / "marker.txt"
    evil = tmp_path / "evil.pt"
    with open(evil, "wb") as f:
        pickle.dump({"actor_state_dict": _WritesAFile(marker)}, f)
    torch.save({"actor_state_dict": _WritesAFile(marker)}, tmp_path / "evil_torch.pt")
    for path in (evil, tmp_path / "evil_torch.pt"):
        with pytest.raises(CheckpointError):
            load_safe(path)
    assert not marker.exists()


def test_missing_and_foreign_files(tmp_path: Path) -> None:
    with pytest.raises(CheckpointError, match="does not exist"):
        load_safe(tmp_path / "nope.pt")
    torch.save({"weights": torch.zeros(2)}, tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match="actor_state_dict"):
        load_safe(tmp_path / "other.pt")
    (tmp_path / "garbage.pt").write_bytes(b"not a zip")
    with pytest.raises(CheckpointError):
        load_safe(tmp_path / "garbage.pt")


def test_atomic_save_leaves_no_partial_file(tmp_path: Path) -> None:
    save_atomic({"actor_state_dict": {"mlp.0.weight": torch.zeros(3, 5)}}, tmp_path / "model_0.pt")
    assert sorted(os.listdir(tmp_path)) == ["model_0.pt"]
    (tmp_path / "config.json").write_text("{}")  # a checkpoint gets the permissions any new file gets
    assert os.stat(tmp_path / "model_0.pt").st_mode & 0o777 == os.stat(tmp_path / "config.json").st_mode & 0o777
    assert load_safe(tmp_path / "model_0.pt")["actor_state_dict"]["mlp.0.weight"].shape == (3, 5)


def test_an_exported_torchscript_controller_is_named_as_such(tmp_path: Path) -> None:
    torch.jit.save(torch.jit.script(torch.nn.Linear(2, 2)), tmp_path / "controller.pt")
    with pytest.raises(CheckpointError, match="is an exported TorchScript controller"):
        load_safe(tmp_path / "controller.pt")


def test_compatibility_checks_task_and_sizes() -> None:
    data = {
        "actor_state_dict": {"mlp.0.weight": torch.zeros(512, 64), "mlp.6.weight": torch.zeros(8, 128)},
        "infos": {"task": "a1_spinal"},
    }
    check_compatible(data, "x.pt", "a1_spinal", 64, 8)
    with pytest.raises(CheckpointError, match="is for task 'a1_spinal'"):
        check_compatible(data, "x.pt", "a1_descending", 64, 8)
    with pytest.raises(CheckpointError, match="sizes 64/8"):
        check_compatible(data, "x.pt", "a1_spinal", 251, 8)


def test_find_checkpoint_picks_newest_run_and_highest_model(tmp_path: Path) -> None:
    for run, models in (("2026-01-01_00-00-00", [0, 50]), ("2026-02-01_00-00-00", [0, 10, 200])):
        (tmp_path / run).mkdir()
        for m in models:
            (tmp_path / run / f"model_{m}.pt").touch()
    assert find_checkpoint(tmp_path, None, None).name == "model_200.pt"
    assert find_checkpoint(tmp_path, "2026-01-01_00-00-00", None).name == "model_50.pt"
    with pytest.raises(CheckpointError, match=r"no model_7\.pt"):
        find_checkpoint(tmp_path, None, 7)


def test_resume_skips_newer_runs_without_checkpoints(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    (tmp_path / "2026-01-01_00-00-00").mkdir()
    (tmp_path / "2026-01-01_00-00-00" / "model_30.pt").touch()
    (tmp_path / "2026-03-01_00-00-00").mkdir()  # an interrupted start: config.json only
    (tmp_path / "2026-03-01_00-00-00" / "config.json").touch()
    assert find_checkpoint(tmp_path, None, None).parent.name == "2026-01-01_00-00-00"
    assert "newest run with a checkpoint is 2026-01-01_00-00-00" in capsys.readouterr().out
    with pytest.raises(CheckpointError, match="holds no model"):
        find_checkpoint(tmp_path, "2026-03-01_00-00-00", None)


def test_a_run_folders_name_comes_back_for_a_resumed_run(tmp_path: Path) -> None:
    from hiercpg.rl.runner import new_run_dir, run_name_of

    assert run_name_of(new_run_dir(tmp_path, "delay_2")) == "delay_2"
    assert run_name_of(new_run_dir(tmp_path)) == ""
    assert run_name_of(tmp_path / "my_run") == ""  # not a folder new_run_dir made


def test_a_truncated_checkpoint_is_one_short_line(tmp_path: Path) -> None:
    path = tmp_path / "model_1.pt"
    torch.save({"actor_state_dict": {"w": torch.zeros(1000, 100)}}, path)
    path.write_bytes(path.read_bytes()[:5000])
    with pytest.raises(CheckpointError, match="truncated or not a torch file") as error:
        load_safe(path)
    assert len(str(error.value)) < 300 and "\n" not in str(error.value)


def test_outputs_go_beside_a_run_checkpoint_and_never_into_the_source_tree(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import hiercpg
    from hiercpg.rl.runner import output_dir

    monkeypatch.setattr(hiercpg, "LOGS_DIR", tmp_path / "logs")
    run = tmp_path / "logs" / "a1_spinal" / "2026-01-01_00-00-00"
    run.mkdir(parents=True)
    assert output_dir(run / "model_5.pt", "a1_spinal", "videos") == run / "videos"
    committed = hiercpg.committed_policy("a1_spinal")
    folder = output_dir(committed, "a1_spinal", "exported")
    assert folder.parent == tmp_path / "logs" / "a1_spinal" / "exported" and folder.is_dir()
    assert output_dir(committed, "a1_spinal", "exported") != folder  # a fresh folder each time


def test_a_widened_actor_acts_as_before_whatever_its_new_inputs() -> None:
    from rsl_rl.models import MLPModel
    from tensordict import TensorDict

    def actor(num_obs: int) -> MLPModel:
        obs = TensorDict({"policy": torch.zeros(2, num_obs)}, batch_size=[2])
        distribution = {"class_name": "GaussianDistribution", "init_std": 0.5}
        return MLPModel(
            obs,
            {"actor": ["policy"]},
            "actor",
            3,
            hidden_dims=[16],
            obs_normalization=True,
            distribution_cfg=distribution,
        )

    torch.manual_seed(0)
    narrow = actor(5)
    narrow.obs_normalizer.update(torch.randn(64, 5) * 3 + 1)  # a normaliser that has seen data
    wide = actor(7)
    wide.load_state_dict(widen_inputs(narrow.state_dict(), 7, "narrow.pt"))
    x = torch.randn(4, 5)
    extra = torch.randn(4, 2) * 10
    narrow.eval(), wide.eval()
    before = narrow(TensorDict({"policy": x}, batch_size=[4]))
    after = wide(TensorDict({"policy": torch.cat([x, extra], dim=1)}, batch_size=[4]))
    assert torch.allclose(before, after, atol=1e-6)
    with pytest.raises(CheckpointError, match="takes 5 observations, more than the task's 4"):
        widen_inputs(narrow.state_dict(), 4, "narrow.pt")
    with pytest.raises(CheckpointError, match="no MLP with an observation normaliser"):
        widen_inputs({"mlp.0.weight": torch.zeros(2, 2)}, 4, "x.pt")
