"""Dotted config overrides: the one path by which the tools change a task's config."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from hiercpg import ROOT_DIR, overrides
from hiercpg.tasks import get_task


def test_fields_are_set_along_the_path_on_copies() -> None:
    cfg = get_task("a1_descending").make_env_cfg()
    items = ["sim.solver_iterations=2", "terrain.courses.platform_columns=5", "commands.vx_range=[0.5, 1]"]
    changed = overrides.apply(cfg, [*items, "terminations.min_base_height=0.1", "sim.native_ccd=true"])
    assert changed.sim.solver_iterations == 2 and changed.terrain.courses.platform_columns == 5
    assert changed.commands.vx_range == (0.5, 1) and changed.terminations.min_base_height == 0.1
    assert changed.sim.native_ccd is True and cfg.sim.native_ccd is False  # the task's config is untouched
    assert cfg.sim.solver_iterations is None and cfg.terrain.courses.platform_columns == 4


def test_a_list_of_sections_can_be_emptied_but_not_filled() -> None:
    train_cfg = get_task("a1_descending").make_train_cfg()
    assert train_cfg.stages and overrides.apply(train_cfg, ["stages=[]"]).stages == ()
    with pytest.raises(ValueError, match="holds tuple"):
        overrides.apply(train_cfg, ["stages=[700]"])


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("sim.solver_iteration=2", "no config field 'solver_iteration'; SimulationCfg has"),
        ("sim=2", "'sim' is a section"),
        ("num_envs=1.5", "holds int (16384), not 1.5"),
        ("sim.native_ccd=1", "holds bool (False), not 1"),
        ("observations.terms=[1]", "holds tuple"),
        ("solver_iterations", "an override is FIELD=VALUE"),
        ("sim.compile_env_step=sometimes", "compile_env_step must be one of"),
    ],
)
def test_a_bad_override_is_one_clear_error(item: str, message: str) -> None:
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[")):
        overrides.apply(get_task("a1_descending").make_env_cfg(), [item])


def test_items_go_to_the_config_they_name() -> None:
    parts = overrides.split(["sim.nconmax=80", "env.njmax=256", "train.algorithm.entropy_coef=0.001"], ["env", "train"])
    assert parts == {"env": ["sim.nconmax=80", "njmax=256"], "train": ["algorithm.entropy_coef=0.001"]}
    with pytest.raises(ValueError, match="env fields only"):
        overrides.split(["train.seed=3"], ["env"])


def test_train_takes_overrides_and_records_them(tmp_path) -> None:
    command = [sys.executable, str(ROOT_DIR / "train.py"), "--num_envs", "4", "--max_iterations", "1"]
    command += ["--device", "cpu", "--log_root", str(tmp_path), "sim.solver_iterations=3", "train.algorithm.gamma=0.98"]
    result = subprocess.run(command, capture_output=True, text=True, cwd=ROOT_DIR, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    (run,) = (tmp_path / "a1_spinal").iterdir()
    config = json.loads((run / "config.json").read_text())
    assert config["env"]["sim"]["solver_iterations"] == 3 and config["train"]["algorithm"]["gamma"] == 0.98
    bad = subprocess.run([*command[:-2], "sim.solvr=3"], capture_output=True, text=True, cwd=ROOT_DIR, timeout=600)
    assert bad.returncode == 2 and "no config field 'solvr'" in bad.stderr and "Traceback" not in bad.stderr


def test_a_term_is_addressed_by_name() -> None:
    env_cfg = get_task("a1_descending").make_env_cfg()
    changed = overrides.apply(env_cfg, ["rewards.terms.feet_stumble.weight=5", "observations.terms.height_map.noise=0"])
    weights = {t.name: t.weight for t in changed.rewards.terms}
    assert weights["feet_stumble"] == 5.0
    assert {n: w for n, w in weights.items() if n != "feet_stumble"} == {
        t.name: t.weight for t in env_cfg.rewards.terms if t.name != "feet_stumble"
    }
    assert next(t for t in changed.observations.terms if t.name == "height_map").noise == 0.0
    with pytest.raises(ValueError, match=r"no term 'feet_stumbel'; the terms are .*feet_stumble"):
        overrides.apply(env_cfg, ["rewards.terms.feet_stumbel.weight=5"])
    with pytest.raises(ValueError, match="'feet_stumble' is a term"):
        overrides.apply(env_cfg, ["rewards.terms.feet_stumble=5"])
    with pytest.raises(ValueError, match="holds function"):
        overrides.apply(env_cfg, ["rewards.terms.feet_stumble.function=x"])
