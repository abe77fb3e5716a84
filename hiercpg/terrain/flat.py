"""Flat ground: one plane, height 0 everywhere."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import torch


@dataclass(frozen=True)
class FlatTerrainCfg:
    """An infinite plane; envs start on a grid spaced env_spacing apart (they never interact)."""

    friction: float = 1.0
    env_spacing: float = 0.0
    """0 puts every robot at the origin: worlds are independent, so nothing needs spreading."""


class FlatTerrain:
    """The phase-1 terrain: a ground plane in MuJoCo geom group 0."""

    def __init__(self, cfg: FlatTerrainCfg, num_envs: int, device: str) -> None:
        self.cfg = cfg
        self.num_envs = num_envs
        self.device = device
        self.env_origins_w = torch.zeros(num_envs, 3, device=device)

    def add_to_spec(self, spec: mujoco.MjSpec) -> None:
        """Add the ground plane (terrain: contype 1, conaffinity 0; robot geoms collide with it only)."""
        spec.worldbody.add_geom(
            name="floor",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[0.0, 0.0, 0.05],
            contype=1,
            conaffinity=0,
            friction=[self.cfg.friction, 0.005, 0.0001],
            group=0,
        )

    def heights(self, points_w: torch.Tensor) -> torch.Tensor:
        """Ground height under world-frame points (..., 2 or 3) -> (...)."""
        return torch.zeros(points_w.shape[:-1], device=points_w.device)
