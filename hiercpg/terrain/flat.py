"""Flat ground: one plane, height 0 everywhere."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import torch

if TYPE_CHECKING:
    from hiercpg.terrain.curriculum import PerWorldFields


@dataclass(frozen=True)
class FlatTerrainCfg:
    """An infinite plane. Worlds are independent, so every robot starts at the origin."""

    friction: float = 1.0

    def make(self, num_envs: int, device: str) -> FlatTerrain:
        return FlatTerrain(self, num_envs, device)


class FlatTerrain:
    """The phase-1 terrain: a ground plane in MuJoCo geom group 0 (the terrain group)."""

    def __init__(self, cfg: FlatTerrainCfg, num_envs: int, device: str) -> None:
        self.cfg = cfg
        self.num_envs = num_envs
        self.device = device
        self.env_origins_w = torch.zeros(num_envs, 3, device=device)

    def add_to_spec(self, spec: mujoco.MjSpec) -> None:
        """Add the ground plane (terrain: contype 1, conaffinity 0; robot geoms collide with it only), with a
        1 m checker texture so that videos show the motion (rendering only: physics ignores materials)."""
        spec.add_texture(
            name="floor_grid",
            type=mujoco.mjtTexture.mjTEXTURE_2D,
            builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
            width=256,
            height=256,
            rgb1=[0.32, 0.42, 0.52],
            rgb2=[0.27, 0.36, 0.45],
            mark=mujoco.mjtMark.mjMARK_EDGE,
            markrgb=[0.55, 0.65, 0.75],
        )
        material = spec.add_material(name="floor_grid", texrepeat=[0.5, 0.5], texuniform=True)
        material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "floor_grid"
        spec.worldbody.add_geom(
            name="floor",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[0.0, 0.0, 0.05],
            contype=1,
            conaffinity=0,
            friction=[self.cfg.friction, 0.005, 0.0001],
            group=0,
            material="floor_grid",
        )

    per_world_model_fields: tuple[str, ...] = ()
    """Flat ground needs no model field per world."""

    def bind(self, mj_model: mujoco.MjModel, geom_xpos: torch.Tensor, per_world: PerWorldFields) -> None:
        """Nothing moves on flat ground."""

    def heights(self, points_xy: torch.Tensor) -> torch.Tensor:
        """Ground height under world-frame points (..., 2) -> (...)."""
        return torch.zeros(points_xy.shape[:-1], device=points_xy.device)

    def scan(self, qpos: torch.Tensor, points_b: torch.Tensor) -> torch.Tensor:
        """The height map (N, P) at scan points (P, 2) around each trunk: flat."""
        return torch.zeros(qpos.shape[0], points_b.shape[0], device=qpos.device)

    def place_boxes(self, base_pos_w: torch.Tensor) -> None:
        """Nothing to place on flat ground."""

    def reset(
        self, mask: torch.Tensor, distance: torch.Tensor, commanded_distance: torch.Tensor, update_curriculum: bool
    ) -> None:
        """No curriculum on flat ground."""

    def log(self) -> dict[str, torch.Tensor]:
        return {}

    def level_histogram(self) -> dict[str, list[int]]:
        """No curriculum levels on flat ground."""
        return {}

    def describe(self, env: int) -> str:
        """A short label of one env's terrain (videos): none on flat ground."""
        return ""

    def training_state(self) -> dict[str, torch.Tensor]:
        return {}

    def load_training_state(self, state: dict[str, torch.Tensor]) -> None:
        """Flat ground keeps no state."""
