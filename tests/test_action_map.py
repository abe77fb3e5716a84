"""The action map: network output -> [-1, 1] -> CPG command, piecewise linear through the zero command."""

from __future__ import annotations

import math

import pytest
import torch

from hiercpg.policies import ActionBlock, ActionMap, offset_blocks, rhythm_blocks


def test_rhythm_blocks_map_linearly_onto_the_cpg_ranges() -> None:
    amap = ActionMap(rhythm_blocks((1.0, 2.0), (0.0, 4.5)), action_scale=0.25)
    raw = torch.tensor([[-4.0] * 8, [0.0] * 8, [2.0] * 8, [40.0] * 8])  # x 0.25 -> -1, 0, 0.5, clipped to 1
    commands, unit = amap(raw)
    assert torch.allclose(unit[:, 0], torch.tensor([-1.0, 0.0, 0.5, 1.0]))
    assert torch.allclose(amap.inputs(commands)["mu"][:, 0], torch.tensor([1.0, 1.5, 1.75, 2.0]))
    nu_high = 2 * math.pi * 4.5
    assert torch.allclose(amap.inputs(commands)["nu"][:, 3], torch.tensor([0.0, nu_high / 2, 0.75 * nu_high, nu_high]))


def test_offset_blocks_keep_action_zero_at_zero_offset_on_an_asymmetric_range() -> None:
    amap = ActionMap(offset_blocks((-0.1, 0.1), (-0.05, 0.2)), action_scale=0.5)
    commands, _ = amap(torch.tensor([[0.0] * 8, [2.0] * 8, [-2.0] * 8, [-1.0] * 8]))
    z = amap.inputs(commands)["z_off"][:, 1]
    assert torch.allclose(z, torch.tensor([0.0, 0.2, -0.05, -0.025]))
    assert torch.allclose(amap.inputs(commands)["x_off"][:, 2], torch.tensor([0.0, 0.1, -0.1, -0.05]))


def test_action_map_survives_metadata_and_torchscript() -> None:
    amap = ActionMap(offset_blocks((-0.12, 0.12), (-0.08, 0.2)), action_scale=0.5)
    rebuilt = ActionMap.from_description(amap.describe())
    raw = torch.randn(16, 8) * 3
    assert torch.allclose(rebuilt(raw)[0], amap(raw)[0])
    assert torch.allclose(torch.jit.script(amap)(raw)[0], amap(raw)[0])


def test_a_block_whose_zero_is_outside_its_range_is_refused() -> None:
    with pytest.raises(ValueError, match="low <= zero <= high"):
        ActionBlock("z_off", 0.05, 0.2, zero=0.0)
