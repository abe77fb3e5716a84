"""The env contract rsl_rl relies on: shapes, resets, terminations, time-outs, graph replay."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
import torch

from hiercpg import RESOURCES_DIR
from hiercpg.envs.config import CommandCfg, TerminationCfg
from hiercpg.envs.legged_env import LeggedEnv
from hiercpg.sim import SimulationCfg
from hiercpg.tasks.a1_spinal import SPINAL_REWARDS
from tests.conftest import quiet_observations, small_cfg


@pytest.fixture(scope="module")
def env(cpu_device: str) -> LeggedEnv:
    return LeggedEnv(small_cfg(4), cpu_device)


def test_observation_and_action_shapes(env: LeggedEnv) -> None:
    obs = env.get_observations()
    assert set(obs.keys()) == {"policy", "critic"}
    # Section III-A-2: CPG 16 + actions 8 + command 3 + contacts 4 + IMU 9 + joints 24.
    assert env.num_obs == 64 and obs["policy"].shape == (4, 64) and obs["critic"].shape == (4, 64)
    assert env.num_actions == 8
    layout = env.obs_layout
    assert layout.slices["cpg_r"] == slice(0, 4) and layout.slices["joint_vel"] == slice(52, 64)
    assert layout.noise_vec.shape == (64,)
    # The noise vector follows the term list: joint velocities get 1.5 * 0.05, the CPG state none.
    assert torch.allclose(layout.noise_vec[52:64], torch.full((12,), 0.075))
    assert layout.noise_vec[0:16].abs().sum() == 0
    next_obs, rewards, dones, extras = env.step(torch.zeros(4, 8))
    assert rewards.shape == (4,) and dones.shape == (4,) and extras["time_outs"].shape == (4,)
    assert torch.isfinite(next_obs["policy"]).all()


def test_get_observations_does_not_step_or_reset(env: LeggedEnv) -> None:
    before = env.sim.qpos.clone()
    length = env.episode_length_buf.clone()
    env.get_observations()
    assert torch.equal(before, env.sim.qpos) and torch.equal(length, env.episode_length_buf)


def test_reset_of_a_subset_leaves_the_others(env: LeggedEnv) -> None:
    for _ in range(5):
        env.step(torch.zeros(4, 8))
    before = env.sim.qpos.clone()
    lengths = env.episode_length_buf.clone()
    env.sim.qpos[1, 0] += 0.3
    moved = env.sim.qpos.clone()
    env.reset_idx(torch.tensor([1]))
    assert torch.equal(env.sim.qpos[[0, 2, 3]], moved[[0, 2, 3]])
    assert not torch.allclose(env.sim.qpos[1], before[1])
    assert env.episode_length_buf[1] == 0 and torch.equal(env.episode_length_buf[[0, 2, 3]], lengths[[0, 2, 3]])
    assert torch.allclose(env.cpg.r[1], torch.ones(4))


def test_time_out_is_reported_and_resets(cpu_device: str) -> None:
    env = LeggedEnv(small_cfg(2, episode_length_s=0.05), cpu_device)  # 5 policy steps
    stand = torch.full((2, 8), -4.0)
    for _ in range(5):
        _, _, dones, extras = env.step(stand)
    assert dones.all() and extras["time_outs"].all()
    assert (env.episode_length_buf == 0).all()
    assert extras["log"]["Episode_Termination/time_out"] == 1.0


def test_tilted_robot_terminates_without_time_out(cpu_device: str) -> None:
    env = LeggedEnv(small_cfg(2), cpu_device)
    env.sim.qpos[0, 3:7] = torch.tensor([0.0, 1.0, 0.0, 0.0])  # upside down
    _, _, dones, extras = env.step(torch.full((2, 8), -4.0))
    assert dones[0] and not dones[1]
    assert not extras["time_outs"][0]


def test_trunk_contact_sensor_triggers_termination(cpu_device: str) -> None:
    cfg = small_cfg(1, terminations=TerminationCfg(max_tilt=10.0, min_base_height=-1.0))
    env = LeggedEnv(cfg, cpu_device)
    env.sim.qpos[0, 2] = 0.1
    env.sim.qpos[0, 3:7] = torch.tensor([0.0, 1.0, 0.0, 0.0])  # on its back: only the trunk can touch
    for _ in range(50):
        _, _, dones, extras = env.step(torch.full((1, 8), -4.0))
        if dones[0]:
            break
    assert dones[0] and not extras["time_outs"][0]
    assert extras["fall_causes"][0].tolist() == [True, False, False]  # trunk contact, no tilt, not low


def test_base_velocity_frames_match_mujoco_sensors(cpu_device: str) -> None:
    env = LeggedEnv(small_cfg(1), cpu_device)
    rng = np.random.default_rng(3)
    quat = rng.normal(size=4)
    env.sim.qpos[0, 3:7] = torch.tensor(quat / np.linalg.norm(quat), dtype=torch.float32)
    env.sim.qvel[0, :6] = torch.tensor(rng.normal(size=6), dtype=torch.float32)
    state = env._refresh_state()
    spec = mujoco.MjSpec.from_file(str(RESOURCES_DIR / env.cfg.robot_xml))
    spec.add_sensor(type=mujoco.mjtSensor.mjSENS_VELOCIMETER, objtype=mujoco.mjtObj.mjOBJ_SITE, objname="imu")
    spec.add_sensor(type=mujoco.mjtSensor.mjSENS_GYRO, objtype=mujoco.mjtObj.mjOBJ_SITE, objname="imu")
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[:] = env.sim.qpos[0].numpy()
    data.qvel[:] = env.sim.qvel[0].numpy()
    mujoco.mj_forward(model, data)
    n = data.sensordata.shape[0]
    velocimeter, gyro = data.sensordata[n - 6 : n - 3], data.sensordata[n - 3 :]
    assert np.allclose(state.base_lin_vel_b[0].numpy(), velocimeter, atol=1e-4)
    assert np.allclose(state.base_ang_vel_b[0].numpy(), gyro, atol=1e-4)


def test_graph_replay_equals_eager_stepping(cpu_device: str) -> None:
    torch.manual_seed(0)
    graph_env = LeggedEnv(small_cfg(2, observations=quiet_observations()), cpu_device)
    eager_env = LeggedEnv(
        small_cfg(2, observations=quiet_observations(), sim=SimulationCfg(use_graph=False)), cpu_device
    )
    assert graph_env.sim.uses_graph and not eager_env.sim.uses_graph
    actions = torch.rand(10, 2, 8) * 2 - 1
    for a in actions:
        graph_env.step(a)
        eager_env.step(a)
    assert torch.allclose(graph_env.sim.qpos, eager_env.sim.qpos, atol=1e-5)


def test_rewards_are_the_explicit_table(env: LeggedEnv) -> None:
    assert [name for name, _, _ in env.rewards.terms] == [t.name for t in SPINAL_REWARDS]
    weights = {name: w for name, _, w in env.rewards.terms}
    assert weights["linear_velocity"] == pytest.approx(10.0 * env.dt)
    assert weights["locomotion_distance"] == pytest.approx(800.0 * env.dt)
    assert env.dt == pytest.approx(0.01)


def test_bad_num_envs_is_a_clear_error(cpu_device: str) -> None:
    with pytest.raises(ValueError, match="num_envs"):
        LeggedEnv(dataclasses.replace(small_cfg(1), num_envs=0), cpu_device)


def test_nonfinite_world_is_reset_and_counted(cpu_device: str) -> None:
    env = LeggedEnv(small_cfg(3), cpu_device)
    env.sim.qvel[1, 7] = float("nan")
    obs, rewards, dones, extras = env.step(torch.full((3, 8), -4.0))
    assert dones[1] and not dones[0] and not dones[2]
    assert extras["log"]["Sim/nonfinite_worlds_per_step"] == 1.0
    assert torch.isfinite(obs["policy"]).all() and torch.isfinite(rewards).all() and rewards[1] == 0.0
    assert torch.isfinite(env.sim.qvel).all()


def test_buffer_overflow_resets_the_world_and_names_the_size_to_raise(cpu_device: str, capsys) -> None:
    # One contact per world cannot hold four standing feet: the contact pool overflows.
    env = LeggedEnv(small_cfg(2, sim=SimulationCfg(nconmax=1)), cpu_device)
    overflowed = False
    for _ in range(3):
        extras = env.step(torch.full((2, 8), -4.0))[3]
        overflowed |= extras["log"]["Sim/overflow_worlds_per_step"] > 0
    assert overflowed
    assert "nconmax" not in capsys.readouterr().err  # the step itself does not wait to read the bits back
    env.poll_overflow()  # what the runner does once per iteration (and the step once per second)
    out, err = capsys.readouterr()
    assert "raise nconmax" in err and "nconmax=1" in err and out == ""  # stderr: --json stdout stays rows only
    env.poll_overflow()
    assert capsys.readouterr().err == ""  # reported once: the poll clears what it reported


def test_a_vx_draw_exponent_above_one_draws_slow_commands_more_often(cpu_device: str) -> None:
    commands = CommandCfg(vx_range=(0.5, 2.0), vx_draw_exponent=2.0)
    env = LeggedEnv(small_cfg(250, commands=commands), cpu_device)
    vx = torch.cat([env._sample_commands()[:, 0] for _ in range(16)])
    assert vx.min() >= 0.5 and vx.max() <= 2.0
    assert abs((vx < 1.0).float().mean().item() - 3**-0.5) < 0.03  # P(u^2 < 1/3) = 0.577; uniform 0.333
    with pytest.raises(ValueError, match="vx_draw_exponent must be above 0"):
        CommandCfg(vx_draw_exponent=0.0)
