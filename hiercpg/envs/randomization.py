"""Domain randomisation for transfer: per-robot masses, friction, motors, PD gains, joints and pushes.

Off by default (phases 1 and 2 train on the nominal robot); the robust tasks turn it on. Each episode
draws a new robot: the reset writes fresh values into per-world copies of the MuJoCo Warp model fields
(hiercpg.sim.Simulation.per_world_model_fields) and into the CPG kernel's per-robot gain factors, inside
the captured reset block, without a host sync. The same ranges as the sim-to-sim presets
(hiercpg.perturb) by default, so the robust policy is trained on what it is tested on.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import torch

from hiercpg.cpg.actuation import CentralPatternGenerator
from hiercpg.sim import Simulation

Range = tuple[float, float]


@dataclass(frozen=True)
class RandomizationCfg:
    """Ranges sampled uniformly per robot and episode; None leaves that property nominal."""

    mass_scale: Range | None = None
    """Every robot body's mass and inertia x this."""
    trunk_added_mass: Range | None = None
    """Added to the trunk [kg] (a payload)."""
    trunk_com_offset: float | None = None
    """Trunk centre of mass shifted by up to this along each axis [m]."""
    friction_scale: Range | None = None
    """Sliding friction of every geom x this (MuJoCo takes the larger of a pair's frictions)."""
    motor_strength: Range | None = None
    """PD torque x this (before the torque limit)."""
    kp_scale: Range | None = None
    kd_scale: Range | None = None
    joint_damping: Range | None = None
    """Added to every leg joint [N m s / rad]."""
    joint_armature: Range | None = None
    """Added to every leg joint's reflected inertia [kg m^2]."""
    push_interval_s: float | None = None
    """Every this many seconds of an episode, the trunk gets a random horizontal velocity kick."""
    push_velocity: float = 0.5
    """Largest kick per horizontal axis [m/s]."""

    @property
    def model_fields(self) -> tuple[str, ...]:
        """The MuJoCo Warp model fields these ranges change (each gets one copy per world)."""
        fields = []
        if self.mass_scale or self.trunk_added_mass:
            fields += ["body_mass", "body_inertia"]
        if self.trunk_com_offset:
            fields.append("body_ipos")
        if self.friction_scale:
            fields.append("geom_friction")
        if self.joint_damping:
            fields.append("dof_damping")
        if self.joint_armature:
            fields.append("dof_armature")
        return tuple(fields)


ROBUST = RandomizationCfg(
    mass_scale=(0.85, 1.15),
    trunk_added_mass=(-0.5, 1.5),
    trunk_com_offset=0.02,
    friction_scale=(0.4, 1.3),
    motor_strength=(0.9, 1.1),
    kp_scale=(0.8, 1.2),
    kd_scale=(0.8, 1.2),
    joint_damping=(0.0, 0.6),
    joint_armature=(0.0, 0.012),
    push_interval_s=6.0,
    push_velocity=0.5,
)
"""The robust variant: the sim-to-sim presets' ranges (masses +-15 %, friction 0.5-1.25, damping and armature
added, PD gains +-20 %), a little wider, plus a payload, a CoM shift, motor strength and pushes."""


class DomainRandomizer:
    """Draws a robot per env at each reset (fixed-shape masked writes, graph-capturable)."""

    def __init__(self, cfg: RandomizationCfg, sim: Simulation, cpg: CentralPatternGenerator, dt: float) -> None:
        self.cfg = cfg
        self.cpg = cpg
        self.num_envs, self.device = sim.num_envs, sim.device
        self.fields = sim.per_world_model_fields(cfg.model_fields)
        """Per-world torch views of the randomised model fields."""
        self.nominal = {name: view[0].clone() for name, view in self.fields.items()}
        model = sim.mj_model
        self._trunk = sim.name_to_id(mujoco.mjtObj.mjOBJ_BODY, "trunk")
        self._leg_dofs = torch.arange(model.nv - 12, model.nv, device=self.device)
        self._push_steps = round(cfg.push_interval_s / dt) if cfg.push_interval_s else 0

    @property
    def enabled(self) -> bool:
        c = self.cfg
        return bool(self.fields or c.motor_strength or c.kp_scale or c.kd_scale or self._push_steps)

    def _uniform(self, bounds: Range, *shape: int) -> torch.Tensor:
        low, high = bounds
        return low + (high - low) * torch.rand(self.num_envs, *shape, device=self.device)

    def _write(self, name: str, values: torch.Tensor, mask: torch.Tensor) -> None:
        view = self.fields[name]
        view[:] = torch.where(mask.view(-1, *[1] * (view.dim() - 1)), values, view)

    def randomize(self, mask: torch.Tensor) -> None:
        """A fresh robot for the envs where mask (N,) is True."""
        c, n = self.cfg, self.num_envs
        if "body_mass" in self.fields:
            scale = self._uniform(c.mass_scale, 1) if c.mass_scale else torch.ones(n, 1, device=self.device)
            body_scale = scale.expand(n, self.nominal["body_mass"].numel()).clone()
            mass = self.nominal["body_mass"] * body_scale
            if c.trunk_added_mass:  # a point payload at the trunk's CoM: mass, no inertia about the CoM
                mass[:, self._trunk] += self._uniform(c.trunk_added_mass)
            self._write("body_mass", mass, mask)
            self._write("body_inertia", self.nominal["body_inertia"] * body_scale.unsqueeze(-1), mask)
        if "body_ipos" in self.fields:
            ipos = self.nominal["body_ipos"].expand(n, -1, -1).clone()
            ipos[:, self._trunk] += self._uniform((-c.trunk_com_offset, c.trunk_com_offset), 3)
            self._write("body_ipos", ipos, mask)
        if "geom_friction" in self.fields:
            friction = self.nominal["geom_friction"].expand(n, -1, -1).clone()
            friction[..., 0] *= self._uniform(c.friction_scale, 1)
            self._write("geom_friction", friction, mask)
        for name, bounds in (("dof_damping", c.joint_damping), ("dof_armature", c.joint_armature)):
            if name in self.fields:
                values = self.nominal[name].expand(n, -1).clone()
                values[:, self._leg_dofs] += self._uniform(bounds, 1)
                self._write(name, values, mask)
        factors = [c.kp_scale, c.kd_scale, c.motor_strength]
        if any(factors):
            gains = torch.stack([self._uniform(b) if b else torch.ones(n, device=self.device) for b in factors], dim=1)
            self.cpg.gain_scale[:] = torch.where(mask.unsqueeze(1), gains, self.cpg.gain_scale)

    def push(self, base_lin_vel_w: torch.Tensor, episode_length: torch.Tensor) -> None:
        """Kick the trunks whose episodes reached a push time: base_lin_vel_w (N, 3) is changed in place."""
        if not self._push_steps:
            return
        due = (episode_length % self._push_steps == 0) & (episode_length > 0)
        kick = self._uniform((-self.cfg.push_velocity, self.cfg.push_velocity), 2)
        base_lin_vel_w[:, :2] += torch.where(due.unsqueeze(1), kick, 0.0)
