"""Perturbed robots for sim-to-sim: a preset changes the compiled MuJoCo model and the PD gains.

The robust-transfer presets: masses +-15 %, friction 0.5-1.25, joint
damping and armature added, PD gains +-20 %. Applied to a CPU MuJoCo model (hiercpg.sim2sim --perturb).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np

from hiercpg.cpg.actuation import PdGains


@dataclass(frozen=True)
class Perturbation:
    """Scales and additions applied to every body, foot-ground contact and leg joint."""

    mass_scale: float = 1.0
    """Body masses and inertias x this."""
    friction_scale: float = 1.0
    """Sliding friction of every geom x this (MuJoCo takes the larger of two geoms' frictions)."""
    joint_damping: float = 0.0
    """Added to every leg joint [N m s / rad]."""
    joint_armature: float = 0.0
    """Added to every leg joint's reflected inertia [kg m^2]."""
    kp_scale: float = 1.0
    kd_scale: float = 1.0

    def apply(self, model: mujoco.MjModel, leg_dofs: np.ndarray) -> None:
        """Change the compiled model in place (leg_dofs: the dof indices of the 12 leg joints)."""
        model.body_mass[:] *= self.mass_scale
        model.body_inertia[:] *= self.mass_scale
        model.geom_friction[:, 0] *= self.friction_scale
        model.dof_damping[leg_dofs] += self.joint_damping
        model.dof_armature[leg_dofs] += self.joint_armature

    def gains(self, pd: PdGains) -> PdGains:
        return dataclasses.replace(pd, kp=pd.kp * self.kp_scale, kd=pd.kd * self.kd_scale)


PRESETS: dict[str, Perturbation] = {
    "nominal": Perturbation(),
    "heavy": Perturbation(mass_scale=1.15),
    "light": Perturbation(mass_scale=0.85),
    "slippery": Perturbation(friction_scale=0.5),
    "grippy": Perturbation(friction_scale=1.25),
    "damped": Perturbation(joint_damping=0.5, joint_armature=0.01),
    "soft_pd": Perturbation(kp_scale=0.8, kd_scale=0.8),
    "stiff_pd": Perturbation(kp_scale=1.2, kd_scale=1.2),
}
