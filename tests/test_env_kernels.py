"""The env's warp kernels (trunk state, reset pose) against their plain-torch references."""

from __future__ import annotations

import math

import pytest
import torch

from hiercpg.envs.kernels import (
    RESET_NOISE_COLUMNS,
    reset_pose,
    reset_pose_reference,
    trunk_state,
    trunk_state_reference,
)
from hiercpg.math import quat_from_euler


def random_trunks(n: int, seed: int) -> tuple[torch.Tensor, ...]:
    g = torch.Generator().manual_seed(seed)
    quat = torch.nn.functional.normalize(torch.randn(n, 4, generator=g), dim=1)
    qpos = torch.cat([torch.randn(n, 3, generator=g), quat, torch.randn(n, 12, generator=g)], dim=1)
    qvel = 2.0 * torch.randn(n, 18, generator=g)
    heading_target = 4.0 * math.pi * (torch.rand(n, generator=g) - 0.5)
    last_pos = qpos[:, :3] + 0.05 * torch.randn(n, 3, generator=g)
    return qpos, qvel, heading_target, last_pos


def test_kernel_equals_the_reference_on_random_states() -> None:
    args = random_trunks(500, seed=0)
    got, expected = trunk_state(*args), trunk_state_reference(*args)
    assert got.shape == (500, 12)
    assert torch.allclose(got, expected, atol=2e-6, rtol=1e-6), (got - expected).abs().max()


@pytest.mark.parametrize(("roll", "pitch", "yaw"), [(0.0, 0.0, 0.0), (0.3, -0.2, 2.5), (-0.1, 0.4, -3.0)])
def test_known_orientations(roll: float, pitch: float, yaw: float) -> None:
    quat = quat_from_euler(torch.tensor([roll]), torch.tensor([pitch]), torch.tensor([yaw]))
    qpos = torch.cat([torch.tensor([[1.0, 2.0, 0.3]]), quat, torch.zeros(1, 12)], dim=1)
    last = torch.tensor([[1.0 - math.cos(yaw), 2.0 - math.sin(yaw), 0.3]])  # 1 m forward along the heading
    out = trunk_state(qpos, torch.zeros(1, 18), torch.tensor([yaw]), last)[0]
    assert torch.allclose(out[6:9], torch.tensor([roll, pitch, 0.0]), atol=1e-5)  # heading error 0
    assert torch.allclose(out[9:12], torch.tensor([1.0, 0.0, 0.0]), atol=1e-5)
    gravity = torch.tensor([math.sin(pitch), -math.sin(roll) * math.cos(pitch), -math.cos(roll) * math.cos(pitch)])
    assert torch.allclose(out[3:6], gravity, atol=1e-5)


def test_heading_error_is_wrapped() -> None:
    quat = quat_from_euler(torch.zeros(2), torch.zeros(2), torch.tensor([3.0, -3.0]))
    qpos = torch.cat([torch.zeros(2, 3), quat, torch.zeros(2, 12)], dim=1)
    out = trunk_state(qpos, torch.zeros(2, 18), torch.tensor([-3.0, 3.0]), torch.zeros(2, 3))
    assert torch.allclose(out[:, 8], torch.tensor([6.0 - 2 * math.pi, 2 * math.pi - 6.0]), atol=1e-5)


def test_kernel_compiles_without_a_graph_break() -> None:
    args = random_trunks(64, seed=1)
    compiled = torch.compile(lambda *a: trunk_state(*a) * 2.0, fullgraph=True, backend="aot_eager")
    assert torch.allclose(compiled(*args), 2.0 * trunk_state_reference(*args), atol=4e-6)


def test_reset_pose_kernel_equals_the_reference_and_leaves_other_envs_alone() -> None:
    n = 300
    g = torch.Generator().manual_seed(2)
    mask = torch.rand(n, generator=g) < 0.3
    noise = 0.3 * (2.0 * torch.rand(n, RESET_NOISE_COLUMNS, generator=g) - 1.0)
    xy, ground = torch.randn(n, 2, generator=g), 0.2 * torch.randn(n, generator=g)
    default = torch.randn(12, generator=g)
    buffers = [torch.randn(n, 19, generator=g), torch.randn(n, 18, generator=g), torch.randn(n, generator=g)]
    buffers.append(torch.randn(n, 3, generator=g))
    ours, theirs = [b.clone() for b in buffers], [b.clone() for b in buffers]
    reset_pose(mask, noise, xy, ground, default, 0.32, *ours)
    reset_pose_reference(mask, noise, xy, ground, default, 0.32, *theirs)
    for got, expected, before in zip(ours, theirs, buffers, strict=True):
        assert torch.allclose(got, expected, atol=1e-6)
        assert torch.equal(got[~mask], before[~mask])
    assert torch.allclose(ours[0][mask, 2], ground[mask] + 0.32)
