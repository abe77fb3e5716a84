"""The oscillators against the closed form of eq. 1-2 and the foot trajectory of eq. 3-4."""

from __future__ import annotations

import math

import torch
import warp as wp

from hiercpg.cpg import CpgCfg
from hiercpg.cpg.actuation import CentralPatternGenerator, PdGains

DT = 0.001


def make_cpg(num_envs: int = 3) -> CentralPatternGenerator:
    return CentralPatternGenerator(num_envs, CpgCfg(), PdGains(), DT, 10, "cpu")


def run_substeps(cpg: CentralPatternGenerator, steps: int) -> None:
    n = cpg.num_envs
    qpos = wp.zeros((n, 19), dtype=float, device="cpu")
    qvel = wp.zeros((n, 18), dtype=float, device="cpu")
    ctrl = wp.zeros((n, 12), dtype=float, device="cpu")
    for _ in range(steps):
        cpg.substep(qpos, qvel, ctrl)


def closed_form_amplitude(t: float, r0: float, v0: float, mu: float, a: float) -> tuple[float, float]:
    """Critically damped solution of r'' = a (a/4 (mu - r) - r')."""
    e0 = r0 - mu
    c = v0 + 0.5 * a * e0
    decay = math.exp(-0.5 * a * t)
    r = mu + (e0 + c * t) * decay
    v = (c - 0.5 * a * (e0 + c * t)) * decay
    return r, v


def test_amplitude_matches_closed_form() -> None:
    cpg = make_cpg(3)
    cpg.reset_masked(torch.ones(3, dtype=torch.bool))
    cpg.r[:] = torch.tensor([[1.0], [2.0], [1.3]])
    cpg.r_dot[:] = torch.tensor([[0.0], [-5.0], [10.0]])
    cpg.mu[:] = torch.tensor([[2.0], [1.0], [1.7]])
    a = CpgCfg().convergence_rate
    for steps in (1, 7, 40):
        start_r, start_v = cpg.r.clone(), cpg.r_dot.clone()
        run_substeps(cpg, steps)
        for env in range(3):
            r, v = closed_form_amplitude(
                steps * DT, start_r[env, 0].item(), start_v[env, 0].item(), cpg.mu[env, 0].item(), a
            )
            assert abs(cpg.r[env, 0].item() - r) < 1e-5
            assert abs(cpg.r_dot[env, 0].item() - v) < 1e-3


def test_amplitude_converges_to_mu() -> None:
    cpg = make_cpg(1)
    cpg.reset_masked(torch.ones(1, dtype=torch.bool))
    cpg.mu[:] = 1.8
    run_substeps(cpg, 200)  # 0.2 s = 15 time constants of 2/a
    assert torch.allclose(cpg.r, torch.full_like(cpg.r, 1.8), atol=1e-4)
    assert cpg.r_dot.abs().max() < 1e-3


def test_phase_advances_at_nu_and_wraps() -> None:
    cpg = make_cpg(1)
    cpg.reset_masked(torch.ones(1, dtype=torch.bool))
    start = cpg.theta.clone()
    cpg.nu[:] = torch.tensor([[2.0, 5.0, 10.0, 20.0]])
    run_substeps(cpg, 500)
    expected = torch.remainder(start + cpg.nu * 0.5, 2 * math.pi)
    assert torch.allclose(cpg.theta, expected, atol=1e-4)
    assert (cpg.theta >= 0).all() and (cpg.theta < 2 * math.pi).all()


def test_foot_trace_follows_swing_and_stance_curves() -> None:
    cfg = CpgCfg()
    cpg = make_cpg(1)
    thetas = torch.linspace(0.0, 2 * math.pi, 4 + 1)[:4] + 0.3
    cpg.r[:] = 1.6
    cpg.theta[:] = thetas
    cpg.x_off[:] = torch.tensor([0.0, 0.02, -0.03, 0.0])
    cpg.z_off[:] = torch.tensor([0.0, 0.0, 0.05, -0.01])
    feet = cpg.foot_targets()[0]
    step_length = cfg.max_step_length * 0.6
    for leg in range(4):
        theta = thetas[leg].item()
        lift = cfg.ground_clearance if math.sin(theta) > 0 else cfg.ground_penetration
        x = -step_length * math.cos(theta) + cpg.x_off[0, leg].item()
        z = -cfg.body_height + lift * math.sin(theta) + cpg.z_off[0, leg].item()
        assert abs(feet[leg, 0].item() - x) < 1e-6
        assert abs(feet[leg, 2].item() - z) < 1e-6
    # Swing (sin > 0) moves the foot forward, stance backward, over +-L_step.
    cpg.x_off.zero_()
    cpg.z_off.zero_()
    cpg.theta[:] = torch.tensor([0.0, math.pi / 2, math.pi, 3 * math.pi / 2])
    feet = cpg.foot_targets()[0]
    assert torch.allclose(feet[:, 0], torch.tensor([-step_length, 0.0, step_length, 0.0]), atol=1e-6)
    assert abs(feet[1, 2].item() - (-cfg.body_height + cfg.ground_clearance)) < 1e-6
    assert abs(feet[3, 2].item() - (-cfg.body_height - cfg.ground_penetration)) < 1e-6


def test_pd_torque_is_clipped_and_power_accumulates() -> None:
    cpg = make_cpg(1)
    cpg.reset_masked(torch.ones(1, dtype=torch.bool))
    qpos = wp.zeros((1, 19), dtype=float, device="cpu")
    qvel = wp.array([[0.0] * 6 + [3.0] * 12], dtype=float, device="cpu")
    ctrl = wp.zeros((1, 12), dtype=float, device="cpu")
    cpg.begin_policy_step()
    for _ in range(10):
        cpg.substep(qpos, qvel, ctrl)
    tau = wp.to_torch(ctrl)
    # Joints at 0 are far from the stance targets (thigh ~0.7, calf ~-1.4): large errors saturate.
    assert tau.abs().max() <= PdGains().torque_limit + 1e-6
    assert torch.isclose(tau.abs().max(), torch.tensor(PdGains().torque_limit))
    expected_power = (tau * 3.0).abs().reshape(4, 3).sum(dim=1)  # same torques in every substep here
    assert torch.allclose(cpg.power[0], expected_power, rtol=1e-4)
