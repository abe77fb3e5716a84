"""The hierarchy as policy heads: descriptions round-trip, the CPG takes only its own inputs, the controller
splits its outputs back per head, and each env lists the heads it runs."""

from __future__ import annotations

import json

import pytest
import torch

from hiercpg.controller import CpgController
from hiercpg.cpg.actuation import CentralPatternGenerator
from hiercpg.envs.legged_env import LeggedEnv
from hiercpg.policies import ActionMap, PolicyHead, offset_blocks, rhythm_blocks
from tests.conftest import small_cfg


def heads() -> tuple[PolicyHead, PolicyHead]:
    return (
        PolicyHead("spinal", 3, ActionMap(rhythm_blocks((1.0, 2.0), (0.0, 4.5)), 0.5)),
        PolicyHead("descending", 5, ActionMap(offset_blocks((-0.1, 0.1), (-0.08, 0.25)), 0.25)),
    )


def test_a_head_description_round_trips_through_json() -> None:
    for head in heads():
        rebuilt = PolicyHead.from_description(json.loads(json.dumps(head.describe())))
        assert (rebuilt.name, rebuilt.num_obs) == (head.name, head.num_obs)
        assert rebuilt.action_map.describe() == head.action_map.describe()


def test_the_cpg_sets_named_inputs_and_refuses_others(cpu_device: str) -> None:
    cfg = small_cfg(2)
    cpg = CentralPatternGenerator(2, cfg.cpg, cfg.pd, 0.001, 10, cpu_device)
    descending = heads()[1].action_map
    commands, _ = descending(torch.ones(2, 8) * 4.0)  # unit +1: each block at its upper bound
    cpg.set_inputs(descending.inputs(commands))
    assert torch.allclose(cpg.x_off, torch.full((2, 4), 0.1)) and torch.allclose(cpg.z_off, torch.full((2, 4), 0.25))
    with pytest.raises(ValueError, match="'phase' is not a CPG input"):
        cpg.set_inputs({"phase": torch.zeros(2, 4)})


def test_the_controller_runs_each_head_on_its_columns_and_splits_the_outputs_back() -> None:
    spinal, descending = heads()
    seen = {}

    class Recorder(torch.nn.Module):
        def __init__(self, name: str, value: float) -> None:
            super().__init__()
            self.name, self.value = name, value

        def forward(self, obs: torch.Tensor) -> torch.Tensor:
            seen[self.name] = obs.shape[1]
            return torch.full((obs.shape[0], 8), self.value)

    controller = CpgController([(spinal, Recorder("spinal", -10.0)), (descending, Recorder("descending", 10.0))])
    commands, actions = controller(torch.zeros(4, 5))
    assert seen == {"spinal": 3, "descending": 5} and commands.shape == actions.shape == (4, 16)
    split = controller.by_head(commands)
    assert list(split) == ["spinal", "descending"]
    assert torch.allclose(split["descending"][:, 4:], torch.full((4, 4), 0.25))  # z_off at its upper bound
    assert torch.allclose(controller.by_head(actions)["spinal"], torch.full((4, 8), -1.0))
    inputs = controller.cpg_inputs(commands)
    assert list(inputs) == ["mu", "nu", "x_off", "z_off"] and torch.equal(inputs["z_off"], split["descending"][:, 4:])
    with pytest.raises(ValueError, match="at least one policy head"):
        CpgController([])


def test_the_spinal_env_runs_one_head_on_its_whole_observation(cpu_device: str) -> None:
    env = LeggedEnv(small_cfg(2), cpu_device)
    assert [(h.name, h.num_obs) for h in env.heads] == [("spinal", env.num_obs)]
    env._apply_heads({"spinal": torch.full((2, 8), 10.0)})
    assert torch.allclose(env.spinal_action, torch.ones(2, 8))
    assert torch.allclose(env.cpg.mu, torch.full((2, 4), env.cfg.cpg.amplitude_range[1]))
