"""Experiment pieces on the CPU: course files -> geometry, the success criterion, bad course files."""

from __future__ import annotations

import csv
import itertools
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from hiercpg import ROOT_DIR, committed_policy
from hiercpg.experiments.common import CourseWalk, PolicySource, descending_policy
from hiercpg.experiments.rough_course import DEFAULT_COURSE
from hiercpg.rl.checkpoints import CheckpointError
from hiercpg.terrain import CurriculumTerrainCfg, load_course
from hiercpg.terrain.courses import course_from_segments
from tests.conftest import random_actor_file


def test_the_paper_course_has_its_segments_in_order() -> None:
    columns, spans = load_course(DEFAULT_COURSE)
    kinds = [k for k, _, _ in spans]
    assert kinds[:7] == ["flat", "stairs_up", "flat", "stairs_down", "flat", "box", "flat"]
    assert kinds.count("gap") == 2 and "uneven" in kinds
    tops = columns[:, 1]
    steps = np.diff(tops[:16])
    assert np.allclose(steps[np.abs(steps) > 1e-6][:5], 0.18)  # five 0.18 m risers up
    box = next((s, e) for k, s, e in spans if k == "box")
    on_box = (columns[:, 0] >= box[0] - 1e-6) & (columns[:, 0] < box[1] - 1e-6)
    assert np.allclose(tops[on_box], 0.30)  # stairs down end at 0, the obstacle is 0.30 m high
    gaps = [(s, e) for k, s, e in spans if k == "gap"]
    assert all(abs((e - s) - 0.25) < 1e-9 for s, e in gaps)
    for start, end in gaps:  # no column covers a gap
        assert not ((columns[:, 0] < end - 1e-6) & (columns[:, 0] + 0.31 > start + 1e-6)).any()
    uneven = next((s, e) for k, s, e in spans if k == "uneven")
    rough = columns[(columns[:, 0] >= uneven[0]) & (columns[:, 0] < uneven[1] - 1e-6), 1:]
    assert np.abs(rough).max() <= 0.08 + 1e-9 and rough.std() > 0.02


def test_fixed_course_terrain_gives_every_env_the_course() -> None:
    columns, _ = course_from_segments(
        [{"type": "flat", "length": 1.0}, {"type": "gap", "width": 0.4}, {"type": "flat", "length": 1.0}],
        0.31,
        np.random.default_rng(0),
    )
    cfg = CurriculumTerrainCfg(fixed_course=tuple(map(tuple, columns.tolist())), curriculum=False)
    terrain = cfg.make(3, "cpu")
    assert cfg.course_end == pytest.approx(columns[-1, 0] + 0.31)
    heights = terrain.heights(torch.tensor([[[0.5, 0.0], [1.4, 0.0], [1.9, 0.0]]]).expand(3, -1, -1))
    assert torch.allclose(heights[:, 0], torch.zeros(3)) and (heights[:, 1] < -0.5).all()  # flat, then the gap
    terrain.reset(torch.ones(3, dtype=torch.bool), torch.full((3,), 9.0), torch.ones(3), update_curriculum=True)
    assert (terrain.levels == 0).all() and terrain.log() == {}


def test_success_needs_the_end_and_no_fall_cause_on_the_way() -> None:
    # Robot 0 got through clean; 1 got through but sank low once (a fall under the full rule, not under contact
    # and tilt alone); 2's trunk touched down; 3 never got to the end.
    nan = float("nan")
    walk = CourseWalk(
        reached=torch.tensor([True, True, False, False]),
        fell=torch.tensor([False, False, True, False]),
        first_causes=torch.tensor([[False, False, False], [False, False, True], [True, False, False], [False] * 3]),
        first_x=torch.tensor([nan, 4.0, 8.7, nan]),
        first_t=torch.tensor([nan, 3.0, 6.0, nan]),
        furthest_x=torch.tensor([20.0, 20.0, 8.7, 5.0]),
        speed=torch.tensor([0.9, 1.6, nan, nan]),
    )
    assert walk.success().tolist() == [True, False, False, False]
    assert walk.success(("trunk_contact", "tilted")).tolist() == [True, True, False, False]
    from hiercpg.experiments.rough_course import trial_records

    spans = [("flat", 0.0, 8.68), ("box", 8.68, 9.92), ("flat", 9.92, 21.0)]
    records = trial_records(walk, 0.9, spans)
    assert [r["ended_by"] for r in records] == ["", "low", "trunk_contact", ""]
    assert [r["ended_in"] for r in records] == ["2:flat", "0:flat", "1:box", "0:flat"]
    assert records[2]["ended_t"] == 6.0 and records[3]["ended_t"] is None and records[1]["success_contact_tilt"]
    assert [r["speed"] for r in records] == [0.9, 1.6, None, None]
    from hiercpg.experiments.rough_course import mean_speed

    assert mean_speed(records[:2]) == 1.25 and mean_speed(records[2:]) is None


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("not json", "is not valid JSON"),
        ("[]", "non-empty JSON list"),
        ('[{"type": "ramp", "length": 1}]', "type must be one of"),
        ('[{"type": "gap"}]', "needs numeric width"),
        ('[{"type": "box", "height": 0.2, "length": 1, "hieght": 0.3}]', "unknown key(s) 'hieght'"),
        ('[{"type": "gap", "widht": 0.2}]', "unknown key(s) 'widht'; a gap segment takes width"),
        ('[{"type": "stairs_up", "step_height": 0.1, "step_width": 0.1, "steps": 3}]', "at least 0.155 m"),
        ('[{"type": "stairs_up", "step_height": true, "step_width": 0.31, "steps": 3}]', "needs numeric step_height"),
        ('[{"type": "stairs_up", "step_height": 0.1, "step_width": 0.31, "steps": 2.5}]', "steps must be a whole"),
    ],
)
def test_bad_course_files_are_one_line_errors(tmp_path: Path, content: str, message: str) -> None:
    course = tmp_path / "course.json"
    course.write_text(content)
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "hiercpg.experiments.rough_course",
            "--checkpoint",
            "x.pt",
            "--course",
            str(course),
            "--device",
            "cpu",
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        cwd=ROOT_DIR,
        timeout=300,
    )
    assert result.returncode == 2 and message in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists()


DESCENDING_OBS = 64 + 1 + 23 * 11
"""a1_descending's observation: the spinal one, the heading error and the 23 x 11 height map."""


@pytest.fixture(scope="module")
def random_policies(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """Untrained spinal and descending actors: enough to run the experiment commands end to end."""
    root = tmp_path_factory.mktemp("policies")
    random_actor_file(root / "spinal.pt", torch.zeros(1, 64), ["policy"], "a1_spinal", 0)
    random_actor_file(root / "desc.pt", torch.zeros(1, DESCENDING_OBS), ["policy"], "a1_descending", 1)
    return root / "spinal.pt", root / "desc.pt"


def run_module(module: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", module, *args], capture_output=True, text=True, cwd=ROOT_DIR, timeout=600
    )


def run_experiment(name: str, policies: tuple[Path, Path], out: Path, *args: str) -> subprocess.CompletedProcess:
    """An experiment command on the CPU with the untrained policies, --json, writing under out."""
    spinal, desc = policies
    common = ["--task", "a1_descending", "--checkpoint", str(desc), "--spinal_checkpoint", str(spinal)]
    common += ["--device", "cpu", "--json"]
    return run_module(f"hiercpg.experiments.{name}", *common, *args, "--out", str(out))


def test_rough_course_command_writes_its_table_trace_and_figure(
    random_policies: tuple[Path, Path], tmp_path: Path
) -> None:
    course = tmp_path / "short.json"
    course.write_text('[{"type": "flat", "length": 1.0}, {"type": "box", "height": 0.1, "length": 0.6}]')
    result = run_experiment(
        "rough_course", random_policies, tmp_path / "out", "--course", str(course), "--vx", "1.0", "--trials", "2"
    )
    assert result.returncode == 0, result.stderr[-2000:]
    row = json.loads(result.stdout.strip().splitlines()[-1])
    assert set(row) == {
        "vx", "trials", "successes", "successes_contact_tilt", "falls", "mean_furthest_x", "most_failed_in",
        "mean_speed_successes",
    }  # fmt: skip
    assert row["trials"] == 2
    assert row["successes"] + row["falls"] <= 2 and row["successes"] <= row["successes_contact_tilt"]
    trials = (tmp_path / "out" / "rough_course_trials.csv").read_text().splitlines()
    assert trials[0].startswith("vx,trial,success,success_contact_tilt,ended_by,ended_x,ended_in") and len(trials) == 3
    assert {p.name for p in (tmp_path / "out").iterdir()} == {
        "config.json",
        "rough_course.csv",
        "rough_course_trials.csv",
        "rough_course_trace.csv",
        "rough_course.png",
    }


def test_flat_ablation_command_switches_the_descending_policy_off(
    random_policies: tuple[Path, Path], tmp_path: Path
) -> None:
    result = run_experiment("flat_ablation", random_policies, tmp_path / "out", "--vx", "1.0", "--num_envs", "2")
    assert result.returncode == 0, result.stderr[-2000:]
    row = json.loads(result.stdout.strip().splitlines()[-1])
    assert {"mean_vx_on", "mean_vx_off", "change", "falls"} <= set(row)
    trace = (tmp_path / "out" / "flat_ablation_trace.csv").read_text().splitlines()
    header = trace[0].split(",")
    offsets = [abs(float(line.split(",")[header.index("FR_x_desc")])) for line in trace[1:]]
    times = [float(line.split(",")[0]) for line in trace[1:]]
    assert all(o == 0.0 for o, t in zip(offsets, times, strict=True) if 5.0 < t <= 10.0)  # off: zero offsets
    assert any(o > 0.0 for o, t in zip(offsets, times, strict=True) if t > 10.0)  # on again


def test_delay_command_runs_every_condition_in_one_batch(random_policies: tuple[Path, Path], tmp_path: Path) -> None:
    result = run_experiment(
        "delays", random_policies, tmp_path / "out", "--delays_ms", "30", "--terrains", "flat", "--trials", "1"
    )
    assert result.returncode == 0, result.stderr[-2000:]
    rows = [json.loads(line) for line in result.stdout.splitlines() if line.startswith("{")]
    conditions = {(r["policy"], r["group"]) for r in rows}
    assert ("descending", "vision") in conditions and ("spinal", "vision") not in conditions  # no map for the spine
    assert len(rows) == 1 + 7 and all(0.0 <= r["success"] <= 1.0 for r in rows)
    assert (tmp_path / "out" / "delays.png").is_file()
    bad = run_module("hiercpg.experiments.delays", "--checkpoint", str(random_policies[1]), "--delays_ms", "15")
    assert bad.returncode == 2 and "multiples of the 10 ms" in bad.stderr


def test_delay_conditions_run_only_the_chosen_pairs(random_policies: tuple[Path, Path], tmp_path: Path) -> None:
    result = run_experiment(
        "delays", random_policies, tmp_path / "out", "--delays_ms", "30", "100", "--terrains", "flat",
        "--trials", "1", "--conditions", "descending:imu",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    rows = [json.loads(line) for line in result.stdout.splitlines() if line.startswith("{")]
    assert [(r["policy"], r["group"], r["delay_ms"]) for r in rows] == [
        ("none", "none", 0),
        ("descending", "imu", 30),
        ("descending", "imu", 100),
    ]
    assert (tmp_path / "out" / "delays.png").is_file()


def test_delay_compare_runs_both_policies_through_the_same_grid(
    random_policies: tuple[Path, Path], tmp_path: Path
) -> None:
    out = tmp_path / "out"
    result = run_experiment(
        "delays", random_policies, out, "--delays_ms", "30", "--terrains", "flat", "--trials", "1",
        "--compare", str(random_policies[1]),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    rows = [json.loads(line) for line in result.stdout.splitlines() if line.startswith("{")]
    assert [r["source"] for r in rows].count("compare") == 8 == [r["source"] for r in rows].count("policy")
    assert {p.name for p in out.iterdir()} >= {"delays.png", "delays_compare.png", "delays_difference.png"}


def test_delay_compare_gives_a_hierarchy_the_same_draws_as_the_first(tmp_path: Path) -> None:
    """Each (terrain, policy) run starts from the same seed, so the second policy's figures do not depend on
    how many random numbers the first one drew (the same hierarchy twice: the same rows)."""
    committed = str(committed_policy("a1_descending_climb"))  # a walking policy: draws change its outcome
    result = run_module(
        "hiercpg.experiments.delays", "--task", "a1_descending_climb", "--device", "cpu", "--json",
        "--delays_ms", "30", "--terrains", "uneven", "--trials", "2", "--conditions", "descending:imu",
        "--compare", committed, "--out", str(tmp_path / "out"),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    rows = [json.loads(line) for line in result.stdout.splitlines() if line.startswith("{")]
    first, second = ([{k: v for k, v in r.items() if k != "source"} for r in rows if r["source"] == s] for s in
                     ("policy", "compare"))  # fmt: skip
    assert len(first) == 2 and first == second


def test_rhythm_command_reports_the_cpg_frequency_per_terrain_for_both_policies(
    random_policies: tuple[Path, Path], tmp_path: Path
) -> None:
    from hiercpg.cpg import CpgCfg

    result = run_experiment(
        "rhythm", random_policies, tmp_path / "out", "--terrains", "flat", "--trials", "2",
        "--compare", str(random_policies[1]),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    rows = [json.loads(line) for line in result.stdout.splitlines() if line.startswith("{")]
    assert [r["source"] for r in rows] == ["policy", "compare"]
    low, high = CpgCfg().frequency_range_hz
    assert all(low - 1e-3 <= r["frequency_hz"] <= high + 1e-3 and r["amplitude"] > 0 for r in rows)
    assert (tmp_path / "out" / "rhythm.csv").is_file() and (tmp_path / "out" / "rhythm.png").is_file()
    with open(tmp_path / "out" / "rhythm_trace.csv") as f:
        trace = list(csv.DictReader(f))
    assert {(r["source"], r["terrain"]) for r in trace} == {("policy", "flat"), ("compare", "flat")}
    times = [float(r["t"]) for r in trace if r["source"] == "policy"]
    assert times[0] == pytest.approx(0.01) and all(b > a for a, b in itertools.pairwise(times))
    assert all(-0.5 < float(r["FR_z_exec"]) < 0.0 for r in trace)  # the foot below its hip


def test_the_difference_is_taken_cell_by_cell() -> None:
    from hiercpg.experiments.delays import difference_rows

    def row(group: str, success: float) -> dict:
        return {"terrain": "flat", "policy": "descending", "group": group, "delay_ms": 30, "success": success}

    difference = difference_rows([row("imu", 1.0), row("vision", 0.4)], [row("vision", 0.6), row("imu", 0.2)])
    assert [r["success"] for r in difference] == [0.8, -0.2]


class _ObsOnlyEnv:
    """What descending_policy reads from an env: its observations, action count and policy contract."""

    num_actions = 8

    def get_observations(self) -> TensorDict:
        return TensorDict({"policy": torch.zeros(1, 251)}, batch_size=[1])

    def policy_contract(self) -> None:
        return None


def test_experiments_load_the_policy_of_the_task_they_are_given(tmp_path: Path) -> None:
    from hiercpg.tasks import get_task

    random_actor_file(tmp_path / "climb.pt", torch.zeros(1, 251), ["policy"], "a1_descending_climb", 0)

    def source(name: str) -> PolicySource:
        task = get_task(name)
        return PolicySource(task, task.make_env_cfg(), str(tmp_path / "climb.pt"))

    actor = descending_policy(_ObsOnlyEnv(), source("a1_descending_climb"), "cpu")
    assert actor(_ObsOnlyEnv().get_observations()).shape == (1, 8)
    with pytest.raises(CheckpointError, match="is for task 'a1_descending_climb', not 'a1_descending'"):
        descending_policy(_ObsOnlyEnv(), source("a1_descending"), "cpu")


def test_segment_at_names_the_segment_that_holds_x() -> None:
    from hiercpg.experiments.rough_course import segment_at

    spans = [("flat", 0.0, 2.0), ("stairs_up", 2.0, 3.55), ("gap", 3.55, 3.8)]
    expected = ["start", "0:flat", "1:stairs_up", "2:gap", "end"]
    assert [segment_at(spans, x) for x in (-0.5, 0.0, 2.0, 3.6, 9.0)] == expected


def test_every_shipped_course_file_loads_with_its_obstacles() -> None:
    from hiercpg import RESOURCES_DIR

    files = sorted((RESOURCES_DIR / "courses").glob("*.json"))
    assert len(files) >= 2
    for path in files:
        columns, spans = load_course(path)
        assert {"stairs_up", "stairs_down", "box", "gap", "uneven"} <= {kind for kind, _, _ in spans}, path.name
        assert np.isfinite(columns[:, 1:]).all()


def test_experiments_write_into_a_fresh_run_folder_unless_told(tmp_path: Path, monkeypatch) -> None:
    import hiercpg
    from hiercpg.experiments.common import experiment_parser, parse_experiment_args, write_run_record

    monkeypatch.setattr(hiercpg, "LOGS_DIR", tmp_path / "logs")
    parser = experiment_parser("test", None)
    first = parse_experiment_args(parser, [], "rough_course")
    second = parse_experiment_args(parser, [], "rough_course")
    assert first.out.parent == tmp_path / "logs" / "experiments" / "rough_course" and first.out != second.out
    assert first.policy.checkpoint.endswith("resources/policies/a1_descending.pt")  # the best committed
    told = parse_experiment_args(parser, ["--out", str(tmp_path / "mine"), "--task", "a1_descending_climb"], "x")
    assert told.out == tmp_path / "mine"
    assert told.policy.checkpoint.endswith("resources/policies/a1_descending_climb.pt")
    assert told.policy.task.name == "a1_descending_climb" and told.policy.env_cfg.offsets.z_range == (-0.08, 0.20)
    assert not (tmp_path / "mine").exists()  # nothing written before the results

    def bad_input(args) -> None:
        raise ValueError("the experiment's own input check failed")

    with pytest.raises(SystemExit) as stopped:  # bad input is refused before a run folder is made
        parse_experiment_args(parser, [], "checked", check=bad_input)
    assert stopped.value.code == 2 and not (tmp_path / "logs" / "experiments" / "checked").exists()
    write_run_record(told)
    record = json.loads((tmp_path / "mine" / "config.json").read_text())  # what ran, beside the CSVs
    assert record["task"] == "a1_descending_climb"
    assert record["policy"] == "resources/policies/a1_descending_climb.pt"
    assert record["spinal_policy"].endswith("a1_spinal.pt") and record["flags"]["seed"] == 0
    saved = torch.load(committed_policy("a1_descending_climb"), weights_only=True)["infos"]["training"]
    assert record["policy_training"] == saved and saved["delay_randomization"]["max_ms"] == 150  # how it trained
    engine = ["--nconmax", "80", "--njmax", "256", "--solver_iterations", "2"]
    raised = parse_experiment_args(parser, ["--out", str(tmp_path / "b"), *engine], "x")
    sim = raised.policy.env_cfg.sim
    assert (sim.nconmax, sim.njmax, sim.solver_iterations) == (80, 256, 2)
    assert told.policy.env_cfg.sim.solver_iterations is None  # the MJCF's, unless told
