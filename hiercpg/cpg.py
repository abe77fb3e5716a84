"""Central pattern generators, foot-trajectory mapping and A1 leg inverse kinematics.

The paper's pipeline (Sections II, III) runs at the physics rate, inside the PD loop:

    amplitude r_i:  r'' = a (a/4 (mu_i - r) - r')           (eq. 1)
    phase theta_i:  theta' = nu_i                             (eq. 2)
    foot x_i = -L_step(r_i) cos(theta_i) + x_off_i            (eq. 3)
    foot z_i = -h + (L_clrnc if sin(theta_i) > 0 else L_pntr) sin(theta_i) + z_off_i   (eq. 4)
    joint targets = IK(foot_i), torques = Kp (q* - q) - Kd q', clipped to the motor limit.

Everything here is written once as Warp functions, so the same code runs inside the captured
decimation graph on CUDA and on warp's CPU device. Legs are ordered FR, FL, RR, RL (Unitree's order)
and each leg's foot target is expressed in its hip (abduction-joint) frame, axes parallel to the trunk.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import warp as wp

LEG_NAMES = ("FR", "FL", "RR", "RL")
JOINT_NAMES = tuple(f"{leg}_{part}_joint" for leg in LEG_NAMES for part in ("hip", "thigh", "calf"))
# Left legs (FL, RL) have their thigh on +y of the hip, right legs (FR, RR) on -y.
LEG_SIDES = (-1.0, 1.0, -1.0, 1.0)


@dataclass(frozen=True)
class CpgCfg:
    """Oscillator and foot-trajectory parameters (values of the CPG-RL family, see docs)."""

    convergence_rate: float = 150.0
    """a in eq. 1 [1/s]; the amplitude is critically damped with time constant 2/a."""
    amplitude_range: tuple[float, float] = (1.0, 2.0)
    """Range of the intrinsic amplitude mu that the spinal action is scaled into."""
    frequency_range_hz: tuple[float, float] = (0.0, 4.5)
    """Range of the intrinsic frequency nu [Hz]; nu is used in rad/s internally."""
    max_step_length: float = 0.15
    """L_step(r) = max_step_length * max(r - 1, 0) [m]: zero at r = 1, the maximum at r = 2."""
    body_height: float = 0.30
    """h: nominal hip-to-foot height [m]."""
    ground_clearance: float = 0.07
    """L_clrnc: maximum foot lift during swing [m]."""
    ground_penetration: float = 0.01
    """L_pntr: maximum foot push below nominal during stance [m]."""
    initial_phases: tuple[float, float, float, float] = (0.0, math.pi, math.pi, 0.0)
    """Trot phases (FR, FL, RR, RL) at reset [rad]."""


@dataclass(frozen=True)
class LegGeometry:
    """A1 leg lengths [m] and joint ranges [rad], as in resources/a1/a1.xml (tests check they agree)."""

    hip_offset: float = 0.08505
    thigh_length: float = 0.2
    calf_length: float = 0.2
    hip_range: tuple[float, float] = (-0.802851, 0.802851)
    thigh_range: tuple[float, float] = (-1.0472, 4.18879)
    calf_range: tuple[float, float] = (-2.69653, -0.916298)


@wp.func
def amplitude_step(r: float, r_dot: float, mu: float, a: float, dt: float) -> wp.vec2:
    """Exact solution of eq. 1 over dt for constant mu (critically damped, double root -a/2)."""
    e = r - mu
    c = r_dot + 0.5 * a * e
    decay = wp.exp(-0.5 * a * dt)
    e_new = (e + c * dt) * decay
    r_dot_new = (c - 0.5 * a * (e + c * dt)) * decay
    return wp.vec2(mu + e_new, r_dot_new)


@wp.func
def foot_target(
    r: float,
    theta: float,
    x_off: float,
    z_off: float,
    side: float,
    max_step_length: float,
    body_height: float,
    clearance: float,
    penetration: float,
    hip_offset: float,
) -> wp.vec3:
    """Eq. 3-4: desired foot position in the hip frame."""
    # r < 1 only occurs transiently after a reset; no negative step lengths.
    step_length = max_step_length * wp.max(r - 1.0, 0.0)
    x = -step_length * wp.cos(theta) + x_off
    s = wp.sin(theta)
    lift = clearance
    if s <= 0.0:
        lift = penetration
    z = -body_height + lift * s + z_off
    return wp.vec3(x, side * hip_offset, z)


@wp.struct
class CpgParams:
    """Scalar parameters of the CPG -> IK -> PD pipeline, passed to the kernel as one struct."""

    dt: float
    convergence_rate: float
    max_step_length: float
    body_height: float
    clearance: float
    penetration: float
    hip_offset: float
    thigh_length: float
    calf_length: float
    kp: float
    kd: float
    torque_limit: float
    power_weight: float
    hip_min: float
    hip_max: float
    thigh_min: float
    thigh_max: float
    calf_min: float
    calf_max: float


@wp.func
def leg_ik(foot: wp.vec3, side: float, params: CpgParams) -> wp.vec3:
    """Analytic A1 leg IK (knee-backward branch): hip-frame foot position -> (hip, thigh, calf) angles.

    A target out of reach is projected onto the workspace along its direction from the hip (the knee
    angle clamped to its joint range), and every angle is kept inside its joint range, so the PD loop
    never chases a pose the leg cannot take.
    """
    l1 = params.hip_offset
    l2 = params.thigh_length
    l3 = params.calf_length
    x = foot[0]
    y = foot[1]
    z = foot[2]
    d = (x * x + y * y + z * z - l1 * l1 - l2 * l2 - l3 * l3) / (2.0 * l2 * l3)
    # cos(q_calf) over the knee range [calf_min, calf_max] (both negative) spans [cos(calf_min), cos(calf_max)].
    d = wp.clamp(d, wp.cos(params.calf_min), wp.cos(params.calf_max))
    q_calf = wp.atan2(-wp.sqrt(1.0 - d * d), d)
    r_yz = wp.sqrt(wp.max(y * y + z * z - l1 * l1, 0.0))
    q_hip = wp.atan2(z, y) + wp.atan2(r_yz, side * l1)
    q_thigh = wp.atan2(-x, r_yz) - wp.atan2(l3 * wp.sin(q_calf), l2 + l3 * wp.cos(q_calf))
    # atan2 sums can leave the (-pi, pi] range; wrap the hip so it stays near zero.
    if q_hip > wp.pi:
        q_hip = q_hip - 2.0 * wp.pi
    if q_hip < -wp.pi:
        q_hip = q_hip + 2.0 * wp.pi
    q_hip = wp.clamp(q_hip, params.hip_min, params.hip_max)
    q_thigh = wp.clamp(q_thigh, params.thigh_min, params.thigh_max)
    return wp.vec3(q_hip, q_thigh, q_calf)


@wp.func
def leg_side(leg: int) -> float:
    """+1 for the left legs (FL, RL), -1 for the right ones (FR, RR)."""
    side = 1.0
    if leg % 2 == 0:
        side = -1.0
    return side


@wp.func
def leg_foot_target(params: CpgParams, r: float, theta: float, x_off: float, z_off: float, leg: int) -> wp.vec3:
    """Eq. 3-4 for one leg with the pipeline's parameters."""
    return foot_target(
        r,
        theta,
        x_off,
        z_off,
        leg_side(leg),
        params.max_step_length,
        params.body_height,
        params.clearance,
        params.penetration,
        params.hip_offset,
    )


@wp.kernel
def cpg_pd_kernel(
    params: CpgParams,
    mu: wp.array2d(dtype=float),
    nu: wp.array2d(dtype=float),
    x_off: wp.array2d(dtype=float),
    z_off: wp.array2d(dtype=float),
    r: wp.array2d(dtype=float),
    r_dot: wp.array2d(dtype=float),
    theta: wp.array2d(dtype=float),
    qpos: wp.array2d(dtype=float),
    qvel: wp.array2d(dtype=float),
    ctrl: wp.array2d(dtype=float),
    power: wp.array2d(dtype=float),
):
    """One physics substep for one leg: integrate the oscillator, map to a foot target, IK, PD torque."""
    world, leg = wp.tid()
    amp = amplitude_step(r[world, leg], r_dot[world, leg], mu[world, leg], params.convergence_rate, params.dt)
    r[world, leg] = amp[0]
    r_dot[world, leg] = amp[1]
    phase = theta[world, leg] + nu[world, leg] * params.dt
    phase = phase - 2.0 * wp.pi * wp.floor(phase / (2.0 * wp.pi))
    theta[world, leg] = phase

    foot = leg_foot_target(params, amp[0], phase, x_off[world, leg], z_off[world, leg], leg)
    q_des = leg_ik(foot, leg_side(leg), params)
    leg_power = 0.0
    for j in range(3):
        q = qpos[world, 7 + 3 * leg + j]
        dq = qvel[world, 6 + 3 * leg + j]
        tau = wp.clamp(params.kp * (q_des[j] - q) - params.kd * dq, -params.torque_limit, params.torque_limit)
        ctrl[world, 3 * leg + j] = tau
        leg_power += wp.abs(tau * dq)
    # Mean mechanical power over the policy step: each substep adds its share.
    power[world, leg] = power[world, leg] + params.power_weight * leg_power


@wp.kernel
def foot_ik_kernel(
    params: CpgParams,
    feet: wp.array2d(dtype=wp.vec3),
    joints: wp.array2d(dtype=wp.vec3),
):
    """IK for arbitrary hip-frame foot positions (used by tests, play and sim-to-sim tools)."""
    world, leg = wp.tid()
    joints[world, leg] = leg_ik(feet[world, leg], leg_side(leg), params)


@wp.kernel
def foot_target_kernel(
    params: CpgParams,
    r: wp.array2d(dtype=float),
    theta: wp.array2d(dtype=float),
    x_off: wp.array2d(dtype=float),
    z_off: wp.array2d(dtype=float),
    feet: wp.array2d(dtype=wp.vec3),
):
    """Eq. 3-4 for a batch of oscillator states (used by tests and the experiments' plots)."""
    world, leg = wp.tid()
    feet[world, leg] = leg_foot_target(
        params, r[world, leg], theta[world, leg], x_off[world, leg], z_off[world, leg], leg
    )


@dataclass(frozen=True)
class PdGains:
    """Joint PD controller run at the physics rate (CPG-RL values)."""

    kp: float = 100.0
    """Stiffness [N*m/rad]."""
    kd: float = 2.0
    """Damping [N*m*s/rad]."""
    torque_limit: float = 33.5
    """A1 motor limit [N*m]; PD torques are clipped to it."""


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
        legs: LegGeometry = LegGeometry(),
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
        self.params = CpgParams()
        self.params.dt = dt
        self.params.convergence_rate = cfg.convergence_rate
        self.params.max_step_length = cfg.max_step_length
        self.params.body_height = cfg.body_height
        self.params.clearance = cfg.ground_clearance
        self.params.penetration = cfg.ground_penetration
        self.params.hip_offset = legs.hip_offset
        self.params.thigh_length = legs.thigh_length
        self.params.calf_length = legs.calf_length
        self.params.kp = gains.kp
        self.params.kd = gains.kd
        self.params.torque_limit = gains.torque_limit
        self.params.power_weight = 1.0 / decimation
        self.params.hip_min, self.params.hip_max = legs.hip_range
        self.params.thigh_min, self.params.thigh_max = legs.thigh_range
        self.params.calf_min, self.params.calf_max = legs.calf_range
        self._initial_phases = torch.tensor(cfg.initial_phases, device=self.r.device)

    def set_rhythm(self, mu: torch.Tensor, nu: torch.Tensor) -> None:
        """The spinal commands (N, 4) each: intrinsic amplitude mu and frequency nu [rad/s]."""
        self.mu[:] = mu
        self.nu[:] = nu

    def set_offsets(self, x_off: torch.Tensor, z_off: torch.Tensor) -> None:
        """The descending commands (N, 4) each: foot offsets x_off, z_off of eq. 3-4 [m]."""
        self.x_off[:] = x_off
        self.z_off[:] = z_off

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
            inputs=[self.params, a["mu"], a["nu"], a["x_off"], a["z_off"], a["r"], a["r_dot"], a["theta"], qpos, qvel],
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


def inverse_kinematics(feet: torch.Tensor, params: CpgParams) -> torch.Tensor:
    """Joint angles (N, 4, 3) for hip-frame foot positions (N, 4, 3), through the kernel's own IK."""
    feet_wp = wp.from_torch(feet.contiguous().float(), dtype=wp.vec3)
    joints = wp.zeros(feet_wp.shape, dtype=wp.vec3, device=feet_wp.device)
    wp.launch(foot_ik_kernel, dim=feet_wp.shape, inputs=[params, feet_wp], outputs=[joints])
    return wp.to_torch(joints)
