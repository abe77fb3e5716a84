"""Reward terms of Table I on hand-made states."""

from __future__ import annotations

import math

import pytest
import torch

from hiercpg.envs import rewards as rew
from hiercpg.envs.state import RobotState

P = rew.RewardParams()


def make_state(n: int = 2, **fields: torch.Tensor) -> RobotState:
    """A standing robot at rest, commanded 1 m/s forward, with the given fields replaced."""
    values = dict(
        base_pos_w=torch.zeros(n, 3),
        base_quat_w=torch.tensor([[1.0, 0, 0, 0]] * n),
        base_lin_vel_b=torch.zeros(n, 3),
        base_ang_vel_b=torch.zeros(n, 3),
        projected_gravity_b=torch.tensor([[0.0, 0, -1]] * n),
        base_euler=torch.zeros(n, 3),
        base_displacement_b=torch.zeros(n, 3),
        joint_pos=torch.zeros(n, 12),
        joint_vel=torch.zeros(n, 12),
        default_joint_pos=torch.zeros(12),
        foot_forces_w=torch.tensor([[[0.0, 0, 30]] * 4] * n),
        foot_contact=torch.ones(n, 4, dtype=torch.bool),
        trunk_contact=torch.zeros(n, dtype=torch.bool),
        power=torch.zeros(n),
        commands=torch.tensor([[1.0, 0, 0]] * n),
        cpg_r=torch.ones(n, 4),
        cpg_r_dot=torch.zeros(n, 4),
        cpg_theta=torch.zeros(n, 4),
        cpg_theta_dot=torch.zeros(n, 4),
        spinal_action=torch.zeros(n, 8),
        descending_action=torch.zeros(n, 8),
        height_map=torch.zeros(n, 0),
        dt=0.01,
    )
    values.update(fields)
    return RobotState(**values)


def test_linear_velocity_is_a_squared_exponential() -> None:
    s = make_state(base_lin_vel_b=torch.tensor([[1.0, 0, 0], [0.5, 0.5, 0.3]]))
    expected = torch.tensor([1.0, math.exp(-(0.25 + 0.25) / 0.25)])
    assert torch.allclose(rew.linear_velocity(s, P), expected)


def test_orientation_terms() -> None:
    s = make_state(base_euler=torch.tensor([[0.1, -0.2, 0.3], [0.0, 0.0, -1.0]]))
    assert torch.allclose(rew.orientation(s, P), torch.tensor([-(0.01 + 0.04), 0.0]))
    assert torch.allclose(rew.orientation_yaw(s, P), torch.tensor([-0.09, -1.0]))


def test_power_penalises_mechanical_power() -> None:
    s = make_state(power=torch.tensor([0.0, 150.0]))
    assert torch.allclose(rew.power(s, P), torch.tensor([0.0, -150.0]))


def test_locomotion_distance_is_capped_at_the_commanded_step() -> None:
    disp = torch.tensor([[0.004, 0.0, 0.0], [0.03, 0.01, 0.0]])
    s = make_state(base_displacement_b=disp)
    # cap = 1 m/s * 0.01 s; the first robot is slower than commanded, the second faster.
    assert torch.allclose(rew.locomotion_distance(s, P), torch.tensor([0.004, 0.01]))
    backwards = make_state(base_displacement_b=torch.tensor([[-0.01, 0.0, 0.0]] * 2))
    assert (rew.locomotion_distance(backwards, P) < 0).all()


def test_feet_contact_forces_penalise_only_the_excess_over_fmax() -> None:
    forces = torch.tensor([[[0.0, 0, 100]] * 4, [[0.0, 0, 200], [0, 0, 180], [30, 40, 0], [0, 0, 0]]])
    s = make_state(foot_forces_w=forces)
    assert torch.allclose(rew.feet_contact_forces(s, P), torch.tensor([0.0, -20.0]))


def test_stumble_and_vertical_surface_contact() -> None:
    forces = torch.tensor([[[0.0, 0, 50]] * 4, [[60.0, 0, 10], [0, 0, 50], [20, 0, 15], [0, 0, 50]]])
    s = make_state(foot_forces_w=forces)
    assert torch.allclose(rew.feet_stumble(s, P), torch.tensor([0.0, -1.0]))
    # Mostly-horizontal contact forces (|F_xy| > |F_z|) mark feet against a riser.
    assert torch.allclose(rew.feet_vertical_surface(s, P), torch.tensor([0.0, -2.0]))


def test_descending_action_penalty() -> None:
    s = make_state(descending_action=torch.tensor([[0.0] * 8, [0.5] * 8]))
    assert torch.allclose(rew.descending_action(s, P), torch.tensor([0.0, -2.0]))


@pytest.mark.parametrize(
    "term",
    [
        rew.linear_velocity,
        rew.orientation,
        rew.orientation_yaw,
        rew.power,
        rew.locomotion_distance,
        rew.feet_contact_forces,
        rew.feet_stumble,
        rew.descending_action,
        rew.feet_vertical_surface,
    ],
)
def test_every_term_returns_one_value_per_env(term: rew.RewardFn) -> None:
    assert term(make_state(3), P).shape == (3,)


def test_the_fall_rule_on_hand_made_states() -> None:
    from hiercpg.envs.config import TerminationCfg

    rule = TerminationCfg()
    # 0: pitched 0.4 rad at a 0.30 m box edge, front feet on the box, hind feet on the ground (a climb);
    # 1: lying on its side; 2: belly down on flat ground; 3: trunk on the box edge; 4: all feet on the box,
    # the trunk 0.10 m above its top; 5: standing on flat ground.
    state = make_state(
        6,
        base_pos_w=torch.tensor([[8.6, 0, 0.44], [0, 0, 0.12], [0, 0, 0.08], [8.6, 0, 0.36], [9, 0, 0.4], [0, 0, 0.3]]),
        base_euler=torch.tensor([[0.0, -0.4, 0], [1.57, 0, 0], [0, 0, 0], [0, -0.3, 0], [0, 0, 0], [0, 0, 0]]),
        trunk_contact=torch.tensor([False] * 3 + [True] + [False] * 2),
    )
    support = torch.tensor([0.15, 0.0, 0.0, 0.15, 0.30, 0.0])  # mean terrain height under the four feet
    causes = rule.fall_causes(state, support)
    assert causes.tolist() == [
        [False, False, False],
        [False, True, False],
        [False, False, True],
        [True, False, False],
        [False, False, True],
        [False, False, False],
    ]
    assert rule.fallen(state, support).tolist() == [False, True, True, True, True, False]
    contact_and_tilt = TerminationCfg(ends_episode=("trunk_contact", "tilted"))
    assert contact_and_tilt.fallen(state, support).tolist() == [False, True, False, True, False, False]
    assert torch.equal(contact_and_tilt.fall_causes(state, support), causes)  # reported all the same
    with pytest.raises(ValueError, match="unknown fall cause"):
        TerminationCfg(ends_episode=("sideways",))


def test_reward_table_weights_by_dt_clips_and_reports_episode_means() -> None:
    terms = (
        rew.RewardTerm("velocity", rew.linear_velocity, 2.0),
        rew.RewardTerm("power", rew.power, 1.0),
        rew.RewardTerm("unused", rew.orientation, 0.0),
    )
    table = rew.RewardTable(terms, P, only_positive=True, dt=0.01, num_envs=2, device="cpu")
    assert [(name, weight) for name, _, weight in table.terms] == [("velocity", 0.02), ("power", 0.01)]
    # env 0 tracks its command (velocity 1) and spends 1 W; env 1 stands (velocity exp(-1/0.25)) and spends 10 W.
    state = make_state(base_lin_vel_b=torch.tensor([[1.0, 0, 0], [0.0, 0, 0]]), power=torch.tensor([1.0, 10.0]))
    expected = torch.tensor([0.02 - 0.01, max(0.02 * math.exp(-4.0) - 0.1, 0.0)])
    assert torch.allclose(table.compute(state), expected)
    unclipped = rew.RewardTable(terms, P, only_positive=False, dt=0.01, num_envs=2, device="cpu")
    assert unclipped.compute(state)[1] < 0.0
    table.compute(state)  # two steps summed per episode
    stats = table.finish_episodes(torch.tensor([1.0, 0.0]), episode_length_s=2.0)
    assert stats["Episode_Reward/velocity"].item() == pytest.approx(2 * 0.02 / 2.0)
    assert stats["Episode_Reward/power"].item() == pytest.approx(-2 * 0.01 / 2.0)
    assert table.episode_sums["power"][0] == 0.0 and table.episode_sums["power"][1] == pytest.approx(-0.2)


def _reward_at_speeds(task_name: str, speeds: list[float]) -> torch.Tensor:
    """The task's per-step reward (its terms and constants) for robots walking straight at these speeds."""
    from hiercpg.tasks import get_task

    rewards = get_task(task_name).make_env_cfg().rewards
    n = len(speeds)
    table = rew.RewardTable(rewards.terms, rewards.params, only_positive=False, dt=0.01, num_envs=n, device="cpu")
    v = torch.tensor(speeds)
    state = make_state(
        n,
        base_lin_vel_b=torch.stack([v, torch.zeros(n), torch.zeros(n)], dim=1),
        base_displacement_b=torch.stack([v * 0.01, torch.zeros(n), torch.zeros(n)], dim=1),
    )
    return table.compute(state)


def test_the_robust_task_makes_overshooting_the_command_cost_like_undershooting() -> None:
    # Commanded 1 m/s. The distance term is capped at the command, so only the tracking term punishes
    # running fast; the robust task's tighter sigma makes that cost comparable to running slow.
    for task_name, least_ratio, most_ratio in (("a1_spinal", 0.0, 0.5), ("a1_spinal_robust", 0.5, 1.0)):
        slow, exact, fast = _reward_at_speeds(task_name, [0.9, 1.0, 1.1]).tolist()
        ratio = (exact - fast) / (exact - slow)
        assert least_ratio < ratio < most_ratio, (task_name, ratio)
