"""The 1 kHz actuation: CPG state for N robots, and the kernel that runs CPG -> IK -> PD on the simulator.

`CentralPatternGenerator` keeps each robot's oscillator state and inputs in warp arrays with zero-copy
torch views; `substep()` launches `cpg_pd_kernel` inside the captured decimation graph (hiercpg.sim), which
integrates eq. 1-2, maps to foot targets (eq. 3-4), solves the IK (hiercpg.cpg) and writes PD torques.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import torch
import warp as wp

from hiercpg.cpg import (
    A1_LEGS,
    CpgCfg,
    CpgParams,
    LegGeometry,
    amplitude_step,
    cpg_params,
    foot_target_kernel,
    leg_foot_target,
    leg_ik,
    leg_side,
    phase_step,
)

# Forward-only kernels (nothing differentiates through them): no adjoint code, about half the compile.
wp.set_module_options({"enable_backward": False})


@dataclass(frozen=True)
class PdGains:
    """Joint PD controller run at the physics rate (CPG-RL values)."""

    kp: float = 100.0
    """Stiffness [N*m/rad]."""
    kd: float = 2.0
    """Damping [N*m*s/rad]."""
    torque_limit: float = 33.5
    """A1 motor limit [N*m]; PD torques are clipped to it."""


@wp.struct
class PdParams:
    """PD gains and the power accumulator's weight, passed to the kernel as one struct."""

    kp: float
    kd: float
    torque_limit: float
    power_weight: float


@wp.kernel
def cpg_pd_kernel(
    params: CpgParams,
    pd: PdParams,
    mu: wp.array2d(dtype=float),
    nu: wp.array2d(dtype=float),
    x_off: wp.array2d(dtype=float),
    z_off: wp.array2d(dtype=float),
    gain_scale: wp.array2d(dtype=float),
    r: wp.array2d(dtype=float),
    r_dot: wp.array2d(dtype=float),
    theta: wp.array2d(dtype=float),
    qpos: wp.array2d(dtype=float),
    qvel: wp.array2d(dtype=float),
    ctrl: wp.array2d(dtype=float),
    power: wp.array2d(dtype=float),
):
    """One physics substep for one leg: integrate the oscillator, map to a foot target, IK, PD torque.

    The simulator's layout lives here: qpos = base (7) then 3 joints per leg, qvel = base (6) then joints,
    ctrl = 12 joint torques."""
    world, leg = wp.tid()
    amp = amplitude_step(r[world, leg], r_dot[world, leg], mu[world, leg], params.convergence_rate, params.dt)
    r[world, leg] = amp[0]
    r_dot[world, leg] = amp[1]
    phase = phase_step(theta[world, leg], nu[world, leg], params.dt)
    theta[world, leg] = phase

    foot = leg_foot_target(params, amp[0], phase, x_off[world, leg], z_off[world, leg], leg)
    q_des = leg_ik(foot, leg_side(leg), params)
    leg_power = 0.0
    kp = pd.kp * gain_scale[world, 0]
    kd = pd.kd * gain_scale[world, 1]
    strength = gain_scale[world, 2]
    for j in range(3):
        q = qpos[world, 7 + 3 * leg + j]
        dq = qvel[world, 6 + 3 * leg + j]
        tau = wp.clamp(strength * (kp * (q_des[j] - q) - kd * dq), -pd.torque_limit, pd.torque_limit)
        ctrl[world, 3 * leg + j] = tau
        leg_power += wp.abs(tau * dq)
    # Mean mechanical power over the policy step: each substep adds its share.
    power[world, leg] = power[world, leg] + pd.power_weight * leg_power


class CentralPatternGenerator:
    """Batched CPG state for num_envs robots x 4 legs, with the substep kernel that drives the PD loop.

    The oscillator state and its inputs live in warp arrays, exposed as zero-copy torch views
    (shape (num_envs, 4)), so the policy writes mu, nu, x_off, z_off in place and the captured graph
    reads them.
    """

    def __init__(
        self,
        num_envs: int,
        cfg: CpgCfg,
        gains: PdGains,
        dt: float,
        decimation: int,
        device: str,
        legs: LegGeometry = A1_LEGS,
    ) -> None:
        self.cfg = cfg
        self.num_envs = num_envs
        shape = (num_envs, 4)
        self._wp = {
            name: wp.zeros(shape, dtype=float, device=device)
            for name in ("mu", "nu", "x_off", "z_off", "r", "r_dot", "theta", "power")
        }
        views = {name: wp.to_torch(arr) for name, arr in self._wp.items()}
        self.mu: torch.Tensor = views["mu"]
        self.nu: torch.Tensor = views["nu"]
        """Intrinsic frequency [rad/s]; also the phase velocity theta_dot (eq. 2)."""
        self.x_off: torch.Tensor = views["x_off"]
        self.z_off: torch.Tensor = views["z_off"]
        self.r: torch.Tensor = views["r"]
        self.r_dot: torch.Tensor = views["r_dot"]
        self.theta: torch.Tensor = views["theta"]
        self.power: torch.Tensor = views["power"]
        """Mean |tau * qdot| per leg over the last policy step [W]; zeroed by begin_policy_step()."""
        self._wp["gain_scale"] = wp.ones((num_envs, 3), dtype=float, device=device)
        self.gain_scale: torch.Tensor = wp.to_torch(self._wp["gain_scale"])
        """(N, 3) per-robot factors on Kp, Kd and the motor torque (all 1 unless randomised)."""
        self.legs = legs
        self.params = cpg_params(cfg, dt, legs)
        self.pd = PdParams()
        self.pd.kp, self.pd.kd, self.pd.torque_limit = gains.kp, gains.kd, gains.torque_limit
        self.pd.power_weight = 1.0 / decimation
        self._initial_phases = torch.tensor(cfg.initial_phases, device=self.r.device)

    INPUTS = ("mu", "nu", "x_off", "z_off")
    """What the policies set: intrinsic amplitude mu and frequency nu [rad/s] (the spinal policy), foot offsets
    x_off, z_off of eq. 3-4 [m] (the descending policy); (N, 4) each."""

    def set_inputs(self, inputs: Mapping[str, torch.Tensor]) -> None:
        """Set the named inputs (a subset of INPUTS, (N, 4) each); the others keep their values."""
        for name, values in inputs.items():
            if name not in self.INPUTS:
                raise ValueError(f"'{name}' is not a CPG input ({', '.join(self.INPUTS)})")
            getattr(self, name)[:] = values

    def reset_masked(self, mask: torch.Tensor) -> None:
        """Start the envs where mask (N,) is True standing (r = 1, zero step length) at the trot phases."""
        column = mask.unsqueeze(1)
        low = self.cfg.amplitude_range[0]
        self.r.masked_fill_(column, low)
        self.mu.masked_fill_(column, low)
        for tensor in (self.r_dot, self.nu, self.x_off, self.z_off):
            tensor.masked_fill_(column, 0.0)
        self.theta[:] = torch.where(column, self._initial_phases, self.theta)

    def begin_policy_step(self) -> None:
        """Zero the power accumulator; the substeps of the next policy step add to it."""
        self.power.zero_()

    def substep(self, qpos: wp.array, qvel: wp.array, ctrl: wp.array) -> None:
        """Launch one CPG -> IK -> PD substep for all envs (graph-capturable)."""
        a = self._wp
        wp.launch(
            cpg_pd_kernel,
            dim=(self.num_envs, 4),
            inputs=[
                self.params,
                self.pd,
                a["mu"],
                a["nu"],
                a["x_off"],
                a["z_off"],
                a["gain_scale"],
                a["r"],
                a["r_dot"],
                a["theta"],
                qpos,
                qvel,
            ],
            outputs=[ctrl, a["power"]],
        )

    def foot_targets(self) -> torch.Tensor:
        """Current eq. 3-4 foot targets in the hip frames, (N, 4, 3) [m]."""
        a = self._wp
        feet = wp.zeros((self.num_envs, 4), dtype=wp.vec3, device=a["r"].device)
        wp.launch(
            foot_target_kernel,
            dim=(self.num_envs, 4),
            inputs=[self.params, a["r"], a["theta"], a["x_off"], a["z_off"]],
            outputs=[feet],
        )
        return wp.to_torch(feet)
