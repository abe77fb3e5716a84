"""Episode_Termination/* shares on hand-made episode ends: causes over all ended episodes, the fall share per
band of the commanded forward speed over that band's ended episodes."""

from __future__ import annotations

import pytest
import torch

from hiercpg.envs.termination_log import termination_shares, vx_bands


def test_the_vx_range_cuts_into_three_equal_bands_and_a_fixed_command_into_none() -> None:
    assert vx_bands((0.5, 2.0)) == [(0.5, 1.0), (1.0, 1.5), (1.5, 2.0)]
    assert vx_bands((1.0, 1.0)) == []


def test_shares_of_the_ended_episodes_overall_by_cause_and_by_speed_band() -> None:
    #            ended:  yes   yes   yes   yes   no    yes
    done = torch.tensor([1.0, 1.0, 1.0, 1.0, 0.0, 1.0])
    time_outs = torch.tensor([False, False, True, False, False, True])
    vx = torch.tensor([0.6, 0.7, 0.8, 1.2, 0.6, 1.9])
    causes = torch.zeros(6, 3, dtype=torch.bool)
    causes[0, 0] = causes[1, 1] = causes[3, 0] = causes[3, 2] = True  # the not-ended env 4 fell too: not counted
    causes[4, 0] = True
    shares = termination_shares(done, time_outs, causes, vx, vx_bands((0.5, 2.0)))
    assert shares["Episode_Termination/time_out"].item() == pytest.approx(2 / 5)
    assert shares["Episode_Termination/fall"].item() == pytest.approx(3 / 5)
    assert shares["Episode_Termination/fall_trunk_contact"].item() == pytest.approx(2 / 5)
    assert shares["Episode_Termination/fall_tilted"].item() == pytest.approx(1 / 5)
    assert shares["Episode_Termination/fall_low"].item() == pytest.approx(1 / 5)
    assert shares["Episode_Termination/fall_vx_0.50-1.00"].item() == pytest.approx(2 / 3)  # 2 of the 3 slow ended
    assert shares["Episode_Termination/fall_vx_1.00-1.50"].item() == pytest.approx(1.0)
    assert shares["Episode_Termination/fall_vx_1.50-2.00"].item() == pytest.approx(0.0)


def test_no_episode_ending_gives_zero_shares_not_nan() -> None:
    shares = termination_shares(
        torch.zeros(2),
        torch.zeros(2, dtype=torch.bool),
        torch.zeros(2, 3, dtype=torch.bool),
        torch.ones(2),
        vx_bands((0.5, 2.0)),
    )
    assert all(torch.isfinite(v) for v in shares.values())
