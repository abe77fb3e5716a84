"""Delay buffers return the value from k steps ago, per env, without leaking across resets."""

from __future__ import annotations

import pytest
import torch

from hiercpg.envs.delays import DelayBuffer, DelayCfg, ObservationDelays, delay_columns


def test_a_delay_of_k_steps_returns_the_value_from_k_steps_ago() -> None:
    buffer = DelayBuffer(num_envs=3, width=2, max_delay=5, device="cpu")
    pushed = []
    for step in range(12):
        values = torch.tensor([[step, -step], [10 + step, 0], [100 + step, 1]], dtype=torch.float32)
        buffer.push(values, reset=torch.ones(3, dtype=torch.bool) if step == 0 else None)
        pushed.append(values)
        for k in range(6):
            expected = pushed[max(step - k, 0)]
            assert torch.equal(buffer.read(k), expected), (step, k)


def test_reset_fills_the_history_of_that_env_only() -> None:
    buffer = DelayBuffer(num_envs=2, width=1, max_delay=3, device="cpu")
    for step in range(4):
        buffer.push(torch.tensor([[float(step)], [float(step)]]))
    buffer.push(torch.tensor([[50.0], [4.0]]), reset=torch.tensor([True, False]))
    assert buffer.read(3)[0].item() == 50.0  # env 0 restarted: its past is its first observation
    assert buffer.read(3)[1].item() == 1.0  # env 1 keeps its history


def test_bad_delays_are_refused() -> None:
    buffer = DelayBuffer(num_envs=1, width=1, max_delay=2, device="cpu")
    with pytest.raises(ValueError, match=r"outside 0\.\.2"):
        buffer.read(3)
    with pytest.raises(ValueError, match="negative"):
        DelayCfg(steps=-1)
    with pytest.raises(ValueError, match="spinal, descending or both"):
        DelayCfg(steps=1, policy="cerebellum")
    with pytest.raises(ValueError, match="delay groups must be among imu, joints, vision, contacts or all"):
        DelayCfg(steps=1, groups=("imu", "gps"))
    assert DelayCfg(steps=1, groups=("all",)).groups == ("all",)


def test_env_delays_only_the_chosen_group_of_the_chosen_policy(cpu_device: str) -> None:
    from hiercpg.envs.legged_env import LeggedEnv
    from tests.conftest import quiet_observations, small_cfg

    cfg = small_cfg(2, observations=quiet_observations(), delay=DelayCfg(steps=3, groups=("imu",)))
    env = LeggedEnv(cfg, cpu_device)
    imu = env.obs_layout.group_columns("imu")
    other = [c for c in range(env.num_obs) if c not in imu]
    clean = [env.get_observations()["critic"].clone()]
    for step in range(8):
        obs = env.step(torch.full((2, 8), 0.5))[0]
        clean.append(obs["critic"].clone())
        assert torch.equal(obs["policy"][:, other], clean[-1][:, other])
        assert torch.equal(obs["policy"][:, imu], clean[max(len(clean) - 1 - 3, 0)][:, imu]), step
    assert len(imu) == 9  # projected gravity, base linear and angular velocity


def test_per_env_delays_read_each_envs_own_past() -> None:
    buffer = DelayBuffer(num_envs=3, width=1, max_delay=4, device="cpu")
    for step in range(6):
        buffer.push(torch.full((3, 1), float(step)), reset=torch.ones(3, dtype=torch.bool) if step == 0 else None)
    assert buffer.read(torch.tensor([0, 2, 4])).flatten().tolist() == [5.0, 3.0, 1.0]


def test_env_set_delays_per_env_and_per_policy(cpu_device: str) -> None:
    from hiercpg.envs.legged_env import LeggedEnv
    from tests.conftest import quiet_observations, small_cfg

    env = LeggedEnv(small_cfg(3, observations=quiet_observations()), cpu_device)
    joints = delay_columns(env.obs_layout, ("joints",))
    env.set_delays(
        torch.tensor([0, 2, 2]),
        joints.expand(3, -1),
        spinal=torch.tensor([True, True, False]),
        descending=torch.zeros(3, dtype=torch.bool),
    )
    clean = [env.get_observations()["critic"].clone()]
    for _ in range(5):
        obs = env.step(torch.zeros(3, 8))[0]
        clean.append(obs["critic"].clone())
    past = clean[-3]
    assert torch.equal(obs["policy"][0], clean[-1][0])  # no delay
    assert torch.equal(obs["policy"][1, joints], past[1, joints])  # 2-step delay of the joint states
    assert torch.equal(obs["policy"][1, ~joints], clean[-1][1, ~joints])
    assert torch.equal(obs["policy"][2], clean[-1][2])  # delayed, but only for the descending policy


def test_resampled_delays_stay_in_range_and_change_only_the_chosen_envs() -> None:
    delays = ObservationDelays(num_envs=200, num_obs=4, device="cpu")
    columns = torch.tensor([True, False, True, False]).expand(200, -1)
    delays.set(
        torch.zeros(200, dtype=torch.long),
        columns,
        torch.ones(200, dtype=torch.bool),
        torch.ones(200, dtype=torch.bool),
        capacity=5,
    )
    first_half = torch.arange(200) < 100
    delays.resample(first_half, 5)
    drawn = delays._steps.clone()
    assert set(drawn[:100].tolist()) == set(range(6)) and (drawn[100:] == 0).all()
    delays.resample(~first_half, 5)
    assert torch.equal(delays._steps[:100], drawn[:100]) and set(delays._steps[100:].tolist()) == set(range(6))
    # Each env reads its own delay from its own past, on the chosen columns only.
    for step in range(7):
        out = delays.apply(torch.full((200, 4), float(step)), just_reset=torch.zeros(200, dtype=torch.bool))
    expected = (6 - delays._steps).float()
    assert torch.equal(out[:, 0], expected) and torch.equal(out[:, 2], expected) and (out[:, 1] == 6.0).all()


def test_an_undelayed_share_of_episodes_draws_no_delay() -> None:
    torch.manual_seed(0)
    delays = ObservationDelays(num_envs=4000, num_obs=2, device="cpu")
    every_env = torch.ones(4000, dtype=torch.bool)
    delays.set(torch.zeros(4000), torch.ones(4000, 2, dtype=torch.bool), every_env, every_env, capacity=4)
    delays.resample(every_env, 4)
    uniform_zeros = (delays._steps == 0).float().mean()
    delays.resample(every_env, 4, undelayed_share=0.5)
    mixed = delays._steps
    # 0.5 undelayed, the other half uniform over 0..4: P(0) = 0.5 + 0.5 / 5 = 0.6 (uniform alone: 0.2).
    assert abs(float(uniform_zeros) - 0.2) < 0.03 and abs(float((mixed == 0).float().mean()) - 0.6) < 0.03
    assert set(mixed.tolist()) == set(range(5))  # the delayed half still draws every delay
    assert torch.equal(delays._mask, delays._columns & (mixed > 0).unsqueeze(1))


def test_training_delay_randomisation_draws_a_delay_per_episode(cpu_device: str) -> None:
    from hiercpg.envs.delays import randomised_delay
    from hiercpg.envs.legged_env import LeggedEnv
    from tests.conftest import small_cfg

    delay = randomised_delay(50, policy_dt=0.01)
    assert (delay.max_steps, delay.groups, delay.policy) == (5, ("imu", "joints", "vision"), "both")
    with pytest.raises(ValueError, match="positive multiple of 10 ms"):
        randomised_delay(25, policy_dt=0.01)
    env = LeggedEnv(small_cfg(16, episode_length_s=0.05, delay=delay), cpu_device)  # 5-step episodes
    imu_only = randomised_delay(50, policy_dt=0.01, groups=("imu",))
    assert imu_only.groups == ("imu",)
    with pytest.raises(ValueError, match="delay groups must be among imu, joints, vision, contacts"):
        randomised_delay(50, policy_dt=0.01, groups=("gps",))
    descending_only = randomised_delay(50, policy_dt=0.01, policy="descending")
    whose = ObservationDelays.from_cfg(descending_only, env.obs_layout, 4, cpu_device)
    assert not whose.spinal.any() and whose.descending.all()  # phase 2's frozen spinal policy sees no delay
    seen = {tuple(env.delays._steps.tolist())}
    for _ in range(12):
        env.step(torch.zeros(16, 8))
        seen.add(tuple(env.delays._steps.tolist()))
    assert len(seen) >= 3  # new draws as episodes end
    assert all(0 <= s <= 5 for steps in seen for s in steps)
