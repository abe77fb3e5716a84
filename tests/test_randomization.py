"""Domain randomisation: per-world model fields and gains drawn at resets, pushes, nominal by default."""

from __future__ import annotations

import torch

from hiercpg.envs.legged_env import LeggedEnv
from hiercpg.envs.randomization import ROBUST, RandomizationCfg
from tests.conftest import small_cfg


def _env(randomization: RandomizationCfg, num_envs: int = 4) -> LeggedEnv:
    torch.manual_seed(0)
    return LeggedEnv(small_cfg(num_envs, randomization=randomization), "cpu")


def test_the_default_robot_is_nominal_and_shared_by_all_worlds(cpu_device: str) -> None:
    env = _env(RandomizationCfg())
    assert not env.randomizer.enabled and env.randomizer.fields == {}
    assert env.sim.model.body_mass.shape[0] == 1  # one copy, read by every world
    assert torch.equal(env.cpg.gain_scale, torch.ones(4, 3))


def test_each_world_gets_its_own_robot_within_the_ranges(cpu_device: str) -> None:
    env = _env(ROBUST, num_envs=6)
    fields, nominal = env.randomizer.fields, env.randomizer.nominal
    assert fields["body_mass"].shape[0] == 6 and env.sim.model.body_mass.shape[0] == 6
    trunk = env.randomizer._trunk
    leg_mass = fields["body_mass"][:, trunk + 1] / nominal["body_mass"][trunk + 1]
    assert (leg_mass >= 0.85 - 1e-6).all() and (leg_mass <= 1.15 + 1e-6).all() and leg_mass.std() > 0
    # The trunk: scaled like the others, plus a payload of -0.5 .. 1.5 kg.
    payload = fields["body_mass"][:, trunk] - nominal["body_mass"][trunk] * leg_mass
    assert (payload >= -0.5 - 1e-5).all() and (payload <= 1.5 + 1e-5).all()
    friction = fields["geom_friction"][..., 0] / nominal["geom_friction"][:, 0]
    assert torch.allclose(friction, friction[:, :1].expand_as(friction))  # one scale per world
    assert (friction >= 0.4 - 1e-6).all() and (friction <= 1.3 + 1e-6).all()
    legs = env.randomizer._leg_dofs
    added = fields["dof_damping"][:, legs] - nominal["dof_damping"][legs]
    assert (added >= 0).all() and (added <= 0.6 + 1e-6).all()
    assert torch.equal(fields["dof_damping"][:, :6], nominal["dof_damping"][:6].expand(6, -1))  # base untouched
    gains = env.cpg.gain_scale
    assert (gains[:, :2] >= 0.8 - 1e-6).all() and (gains[:, :2] <= 1.2 + 1e-6).all()
    assert (gains[:, 2] >= 0.9 - 1e-6).all() and (gains[:, 2] <= 1.1 + 1e-6).all()


def test_a_reset_draws_a_new_robot_only_for_the_reset_envs(cpu_device: str) -> None:
    env = _env(ROBUST)
    before = {name: view.clone() for name, view in env.randomizer.fields.items()}
    gains = env.cpg.gain_scale.clone()
    env.reset_idx(torch.tensor([2]))
    for name, view in env.randomizer.fields.items():
        assert torch.equal(view[[0, 1, 3]], before[name][[0, 1, 3]]), name
    assert not torch.equal(env.randomizer.fields["body_mass"][2], before["body_mass"][2])
    assert torch.equal(env.cpg.gain_scale[[0, 1, 3]], gains[[0, 1, 3]]) and not torch.equal(
        env.cpg.gain_scale[2], gains[2]
    )


def test_the_motor_strength_factor_reaches_the_torques(cpu_device: str) -> None:
    env = _env(RandomizationCfg())
    env.cpg.gain_scale[1, 2] = 0.0  # robot 1's motors give nothing
    env.step(torch.zeros(4, 8))
    assert (env.sim.ctrl[1] == 0).all() and (env.sim.ctrl[0] != 0).any()


def test_pushes_kick_the_trunk_at_the_push_interval(cpu_device: str) -> None:
    push = RandomizationCfg(push_interval_s=0.03, push_velocity=2.0)  # every 3 policy steps
    env, twin = _env(push, 2), _env(RandomizationCfg(), 2)
    for env_ in (env, twin):
        env_.episode_length_buf.zero_()
    stand = torch.full((2, 8), -4.0)
    for step in range(1, 4):
        for env_ in (env, twin):
            torch.manual_seed(step)
            env_.step(stand)
        kicked = (env.sim.qvel[:, :2] - twin.sim.qvel[:, :2]).abs().max()
        assert (kicked > 0.1) == (step == 3), step
