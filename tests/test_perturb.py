"""Perturbed robots for sim-to-sim: each preset changes the model and gains by what it says."""

from __future__ import annotations

import numpy as np
import pytest

from hiercpg import A1_XML
from hiercpg.cpg.actuation import PdGains
from hiercpg.perturb import PRESETS, Perturbation
from hiercpg.sim2sim import MujocoA1


def test_a_perturbation_scales_masses_friction_and_adds_damping() -> None:
    nominal = MujocoA1(A1_XML, 0.001)
    changed = MujocoA1(A1_XML, 0.001, Perturbation(mass_scale=1.15, friction_scale=0.5, joint_damping=0.5))
    a, b = nominal.model, changed.model
    assert np.allclose(b.body_mass, 1.15 * a.body_mass) and np.allclose(b.body_inertia, 1.15 * a.body_inertia)
    assert np.allclose(b.geom_friction[:, 0], 0.5 * a.geom_friction[:, 0])
    assert np.allclose(b.geom_friction[:, 1:], a.geom_friction[:, 1:])  # torsional, rolling unchanged
    legs = nominal.joint_dof
    assert np.allclose(b.dof_damping[legs], a.dof_damping[legs] + 0.5)
    assert np.allclose(b.dof_damping[: legs.min()], a.dof_damping[: legs.min()])  # the free joint untouched
    assert MujocoA1(A1_XML, 0.001, PRESETS["nominal"]).model.body_mass.sum() == pytest.approx(a.body_mass.sum())


def test_pd_presets_scale_the_gains() -> None:
    pd = PdGains(kp=100.0, kd=2.0, torque_limit=33.5)
    assert PRESETS["soft_pd"].gains(pd) == PdGains(kp=80.0, kd=1.6, torque_limit=33.5)
    assert PRESETS["heavy"].gains(pd) == pd
    assert set(PRESETS) >= {"nominal", "heavy", "light", "slippery", "grippy", "damped", "soft_pd", "stiff_pd"}
