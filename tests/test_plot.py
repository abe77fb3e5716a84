"""Training curves from TensorBoard events: a run and its resumed continuation, one panel or several."""

from __future__ import annotations

from pathlib import Path

import pytest
from torch.utils.tensorboard import SummaryWriter

from hiercpg import plot


def write_run(folder: Path, steps: range) -> Path:
    writer = SummaryWriter(str(folder))
    for step in steps:
        writer.add_scalar("Curriculum/level_stairs_up", step / 10, step)
        writer.add_scalar("Curriculum/level_gaps", step / 20, step)
    writer.close()
    return folder


@pytest.fixture
def drawn(monkeypatch) -> list[tuple[str | None, str | None, list]]:
    """(colour, label, x values) of every line the plot draws, in order."""
    import matplotlib.axes

    lines = []
    original = matplotlib.axes.Axes.plot

    def recording_plot(self, *args, **kwargs):
        lines.append((kwargs.get("color"), kwargs.get("label"), list(args[0])))
        return original(self, *args, **kwargs)

    monkeypatch.setattr(matplotlib.axes.Axes, "plot", recording_plot)
    return lines


def test_a_lineage_is_one_coloured_series_per_tag_on_one_axis(tmp_path: Path, drawn: list) -> None:
    runs = [write_run(tmp_path / "a", range(0, 5)), write_run(tmp_path / "b", range(5, 10))]
    tags = ["Curriculum/level_stairs_up", "Curriculum/level_gaps"]
    out = plot.main([*map(str, runs), "--out", str(tmp_path / "levels.png"), "--one_axis", "--tags", *tags])
    assert out.stat().st_size > 0
    # Per tag: both runs' segments in the same colour, labelled once; the tags in different colours.
    assert [(c, label) for c, label, _ in drawn] == [
        ("C0", "level_stairs_up"),
        ("C0", None),
        ("C1", "level_gaps"),
        ("C1", None),
    ]
    assert drawn[1][2] == [5, 6, 7, 8, 9]


def test_missing_runs_and_tags_are_one_line_errors(tmp_path: Path, capsys) -> None:
    with pytest.raises(SystemExit) as missing:
        plot.main([str(tmp_path / "nope"), "--out", str(tmp_path / "x.png")])
    assert missing.value.code == 2 and "does not exist" in capsys.readouterr().err
    run = write_run(tmp_path / "a", range(3))
    with pytest.raises(SystemExit):
        plot.main([str(run), "--out", str(tmp_path / "x.png"), "--tags", "Train/none"])
    assert "none of the tags" in capsys.readouterr().err


def test_a_resumed_runs_first_episode_of_statistics_is_left_out(tmp_path: Path) -> None:
    import json

    resumed = tmp_path / "b"
    writer = SummaryWriter(str(resumed))
    for step in range(100, 130):
        writer.add_scalar("Train/mean_reward", float(step), step)
    writer.close()
    env = {"episode_length_s": 20.0, "physics_dt": 0.001, "decimation": 10}
    (resumed / "config.json").write_text(json.dumps({"env": env, "train": {"num_steps_per_env": 100}}))
    assert plot.episode_iterations(resumed) == 20  # 2000 policy steps / 100 per iteration
    assert plot.episode_iterations(tmp_path) == 0  # no config.json
    series = plot.read_scalars(resumed, ["Train/mean_reward"])["Train/mean_reward"]
    assert [step for step, _ in plot.drop_restart(series, 20)] == list(range(120, 130))


def test_axis_labels_say_what_a_tag_counts() -> None:
    assert plot.axis_label(["Episode_Reward/linear_velocity"], False) == "linear_velocity [episode sum / s]"
    assert plot.axis_label(["Curriculum/level_gaps", "Curriculum/level_uneven"], True) == "value [row]"
    assert plot.axis_label(["Policy/mean_std"], False) == "mean_std"


def test_side_by_side_runs_keep_every_point_and_get_one_colour_each(tmp_path: Path, drawn: list) -> None:
    import json

    runs = []
    for name in ("captured", "compiled"):
        writer = SummaryWriter(str(tmp_path / name))
        for step in range(30):
            writer.add_scalar("Train/mean_reward", float(step), step)
        writer.close()
        env = {"episode_length_s": 20.0, "physics_dt": 0.001, "decimation": 10}
        (tmp_path / name / "config.json").write_text(json.dumps({"env": env, "train": {"num_steps_per_env": 100}}))
        runs.append(str(tmp_path / name))
    plot.main([*runs, "--out", str(tmp_path / "ab.png"), "--tags", "Train/mean_reward", "--side_by_side"])
    # Both from iteration 0 (a lineage would drop the second run's first episode, 20 iterations here).
    assert drawn == [("C0", "captured", list(range(30))), ("C1", "compiled", list(range(30)))]
