"""Observation layout on hand-made states: sizes, slices and noise derived from the term list."""

from __future__ import annotations

import torch

from hiercpg.envs import observations as obs
from hiercpg.tasks.a1_spinal import SPINAL_TERMS
from tests.test_rewards import make_state


def test_the_spinal_layout_is_derived_from_its_terms() -> None:
    layout = obs.ObservationLayout(SPINAL_TERMS, make_state(3))
    widths = {name: s.stop - s.start for name, s in layout.slices.items()}
    assert widths == {
        "cpg_r": 4,
        "cpg_r_dot": 4,
        "cpg_theta": 4,
        "cpg_theta_dot": 4,
        "last_action": 8,
        "command": 3,
        "foot_contact": 4,
        "projected_gravity": 3,
        "base_lin_vel": 3,
        "base_ang_vel": 3,
        "joint_pos": 12,
        "joint_vel": 12,
    }
    assert layout.size == 64 == layout.noise_vec.numel()
    # The noise vector is each term's noise in observation units (noise x scale), over that term's columns.
    velocity = layout.slices["base_lin_vel"]
    assert torch.allclose(layout.noise_vec[velocity], torch.full((3,), 0.1 * 2.0))
    assert (layout.noise_vec[layout.slices["cpg_r"]] == 0).all()


def test_compute_scales_each_term_and_keeps_the_order() -> None:
    state = make_state(2, base_lin_vel_b=torch.tensor([[1.0, 2.0, 3.0], [0.0, 0.0, -1.0]]))
    terms = (
        obs.ObsTerm("command", obs.velocity_command, scale=2.0),
        obs.ObsTerm("base_lin_vel", obs.base_lin_vel, scale=0.5, group="imu"),
    )
    layout = obs.ObservationLayout(terms, state)
    values = layout.compute(state)
    assert values.shape == (2, 6)
    assert torch.equal(values[:, :3], 2.0 * state.commands)
    assert torch.equal(values[0, 3:], torch.tensor([0.5, 1.0, 1.5]))
    assert layout.group_columns("imu") == [3, 4, 5]
    assert layout.group_mask(["imu"]).tolist() == [False] * 3 + [True] * 3


def test_the_height_scan_term_is_legged_gyms_clipped_offset() -> None:
    state = make_state(1, base_pos_w=torch.tensor([[0.0, 0.0, 0.8]]), height_map=torch.tensor([[0.0, 0.2, -1.0]]))
    assert torch.allclose(obs.base_height_over_map(state), torch.tensor([[0.3, 0.1, 1.0]]))


def test_the_foot_force_ratio_tells_a_riser_from_ground() -> None:
    forces = torch.tensor([[[0.0, 0.0, 0.0], [5.0, 0.0, 50.0], [-30.0, 40.0, 0.0], [0.0, 30.0, 5.0]]])
    ratio = obs.foot_force_ratio(make_state(1, foot_forces_w=forces))
    # in the air 0; standing, |F_xy| / (|F_z| + 10 N) = 5 / 60; against a face, clipped at 3; 30 / 15 = 2
    assert torch.allclose(ratio, torch.tensor([[0.0, 5.0 / 60.0, 3.0, 2.0]]))
