"""Sim-to-sim in plain CPU MuJoCo, with our MJCF and with one that ships position servos."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import mujoco
import pytest

from hiercpg import A1_XML, ROOT_DIR, committed_policy
from hiercpg.export import export


@pytest.fixture(scope="module")
def committed_export(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The committed spinal policy, exported."""
    return export("a1_spinal", committed_policy("a1_spinal"), tmp_path_factory.mktemp("exp") / "e")


def run_sim2sim(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hiercpg.sim2sim", *args], capture_output=True, text=True, cwd=ROOT_DIR, timeout=600
    )


def servo_model(tmp_path: Path) -> Path:
    """Our A1 with position servos (kp 80) instead of motors and unnamed foot geoms, like public A1 models."""
    spec = mujoco.MjSpec.from_file(str(A1_XML))
    for actuator in spec.actuators:
        actuator.set_to_position(kp=80.0, kv=1.0)
        actuator.ctrlrange = [-3.0, 3.0]
    for sensor in list(spec.sensors):
        spec.delete(sensor)  # hiercpg's contact sensors name the feet; sim2sim needs neither
    for geom in spec.geoms:
        if geom.name.endswith("_foot"):
            geom.name = ""
    path = tmp_path / "a1_servos.xml"
    path.write_text(spec.to_xml())
    return path


def test_committed_policy_walks_in_cpu_mujoco(committed_export: Path, tmp_path: Path) -> None:
    result = run_sim2sim("--policy", str(committed_export), "--duration", "4", "--vx", "1.0", "--json")
    assert result.returncode == 0, result.stderr[-2000:]
    row = json.loads(result.stdout.strip().splitlines()[-1])
    assert row["falls"] == 0 and row["num_envs"] == 1
    assert abs(row["mean_vx"] - 1.0) < 0.2  # tracking carries over from MuJoCo Warp to C MuJoCo
    servos = run_sim2sim(
        "--policy",
        str(committed_export),
        "--duration",
        "4",
        "--vx",
        "1.0",
        "--json",
        "--model",
        str(servo_model(tmp_path)),
    )
    assert servos.returncode == 0, servos.stderr[-2000:]
    servo_row = json.loads(servos.stdout.strip().splitlines()[-1])
    # The model's own servos are switched off, so the result is the same robot's.
    assert servo_row["falls"] == 0 and abs(servo_row["mean_vx"] - row["mean_vx"]) < 0.05


def test_bad_inputs_are_one_line_errors(committed_export: Path, tmp_path: Path) -> None:
    missing = run_sim2sim("--policy", str(tmp_path))
    assert missing.returncode == 2 and "no metadata.json" in missing.stderr
    model = tmp_path / "no_names.xml"
    model.write_text('<mujoco><worldbody><body><freejoint/><geom size="0.1"/></body></worldbody></mujoco>')
    wrong = run_sim2sim("--policy", str(committed_export), "--model", str(model))
    assert wrong.returncode == 2 and "no joint named 'FR_hip_joint'" in wrong.stderr
    assert "Traceback" not in wrong.stderr
    (tmp_path / "bad.json").write_text("{}")
    not_mjcf = run_sim2sim("--policy", str(committed_export), "--model", str(tmp_path / "bad.json"))
    assert not_mjcf.returncode == 2 and "is not a MuJoCo MJCF (.xml) file" in not_mjcf.stderr
    assert len(not_mjcf.stderr.strip().splitlines()) == 1


def test_a_crafted_weights_file_runs_no_code(committed_export: Path, tmp_path: Path) -> None:
    import pickle
    import shutil

    folder = tmp_path / "evil_export"
    shutil.copytree(committed_export, folder)
    marker = tmp_path / "pwned.txt"

    class WritesAFile:
        def __reduce__(self):
            return (Path.write_text, (marker, "pwned"))

    with open(folder / "weights.pt", "wb") as f:
        pickle.dump({"spinal_actor_state_dict": WritesAFile()}, f)
    result = run_sim2sim("--policy", str(folder), "--duration", "3")
    assert result.returncode == 2 and "refusing to load" in result.stderr
    assert not marker.exists()


def test_perturbed_presets_run_side_by_side(committed_export: Path) -> None:
    args = ("--policy", str(committed_export), "--duration", "1.5", "--warmup", "0.5", "--vx", "1.0", "--json")
    result = run_sim2sim(*args, "--perturb", "nominal", "slippery")
    assert result.returncode == 0, result.stderr[-2000:]
    rows = [json.loads(line) for line in result.stdout.strip().splitlines()]
    assert [row["perturb"] for row in rows] == ["nominal", "slippery"]
    unknown = run_sim2sim(*args, "--perturb", "icy")
    assert unknown.returncode == 2 and "invalid choice: 'icy'" in unknown.stderr
