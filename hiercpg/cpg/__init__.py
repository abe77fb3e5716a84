"""Central pattern generators, foot-trajectory mapping and A1 leg inverse kinematics: the math alone.

The paper's pipeline (Sections II, III), per leg:

    amplitude r_i:  r'' = a (a/4 (mu_i - r) - r')           (eq. 1)
    phase theta_i:  theta' = nu_i                             (eq. 2)
    foot x_i = -L_step(r_i) cos(theta_i) + x_off_i            (eq. 3)
    foot z_i = -h + (L_clrnc if sin(theta_i) > 0 else L_pntr) sin(theta_i) + z_off_i   (eq. 4)
    joint targets = IK(foot_i)

written once as Warp functions, so the same code runs inside the captured decimation graph on CUDA and
on warp's CPU device. hiercpg.cpg.actuation runs them at 1 kHz with the PD loop on the simulator's
state. Legs are ordered FR, FL, RR, RL (Unitree's order) and each leg's foot target is expressed in its
hip (abduction-joint) frame, axes parallel to the trunk.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import warp as wp

# Forward-only kernels (nothing differentiates through them): no adjoint code, about half the compile.
wp.set_module_options({"enable_backward": False})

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


A1_LEGS = LegGeometry()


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
def phase_step(theta: float, nu: float, dt: float) -> float:
    """Eq. 2 over dt, wrapped to [0, 2 pi)."""
    phase = theta + nu * dt
    return phase - 2.0 * wp.pi * wp.floor(phase / (2.0 * wp.pi))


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
    """Scalar parameters of eq. 1-4 and the leg IK, passed to warp kernels as one struct (see cpg_params)."""

    dt: float
    convergence_rate: float
    max_step_length: float
    body_height: float
    clearance: float
    penetration: float
    hip_offset: float
    thigh_length: float
    calf_length: float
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


def cpg_params(cfg: CpgCfg, dt: float, legs: LegGeometry = A1_LEGS) -> CpgParams:
    """The warp parameter struct of eq. 1-4 and the IK for one substep of dt seconds."""
    params = CpgParams()
    params.dt = dt
    params.convergence_rate = cfg.convergence_rate
    params.max_step_length = cfg.max_step_length
    params.body_height = cfg.body_height
    params.clearance = cfg.ground_clearance
    params.penetration = cfg.ground_penetration
    params.hip_offset = legs.hip_offset
    params.thigh_length = legs.thigh_length
    params.calf_length = legs.calf_length
    params.hip_min, params.hip_max = legs.hip_range
    params.thigh_min, params.thigh_max = legs.thigh_range
    params.calf_min, params.calf_max = legs.calf_range
    return params


def inverse_kinematics(feet: torch.Tensor, params: CpgParams) -> torch.Tensor:
    """Joint angles (N, 4, 3) for hip-frame foot positions (N, 4, 3), through the kernel's own IK."""
    feet_wp = wp.from_torch(feet.contiguous().float(), dtype=wp.vec3)
    joints = wp.zeros(feet_wp.shape, dtype=wp.vec3, device=feet_wp.device)
    wp.launch(foot_ik_kernel, dim=feet_wp.shape, inputs=[params, feet_wp], outputs=[joints])
    return wp.to_torch(joints)
