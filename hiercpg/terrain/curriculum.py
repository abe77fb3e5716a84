"""Curriculum terrain built from boxes that each world places for itself.

Every world holds the same small pool of static box geoms. Each policy step, `place_boxes` moves a
world's pool onto the columns of its own course around its robot (a treadmill: the pool follows the
robot), by writing the per-world `geom_xpos` that MuJoCo Warp never rewrites for static geoms. So
each world tests only `2 * window_columns` terrain boxes in its broadphase, however long the course
and however many levels and types the curriculum has.

Rows of the curriculum are difficulty levels, columns are terrain types (TERRAIN_TYPES); the
promotion rules are legged_gym's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np
import torch

from hiercpg.terrain import kernels
from hiercpg.terrain.courses import TERRAIN_TYPES, CourseCfg, make_course_bank

PerWorldFields = Callable[[tuple[str, ...]], dict[str, torch.Tensor]]
"""Model field names -> per-world (N, ...) views of them (hiercpg.sim.Simulation.per_world_model_fields)."""

PARKED_Z = -100.0
"""Where unused boxes wait, far below everything."""


@dataclass(frozen=True)
class CurriculumTerrainCfg:
    """Curriculum grid, box pool and promotion rules."""

    courses: CourseCfg = field(default_factory=CourseCfg)
    num_levels: int = 10
    """Rows: difficulty 0 .. 1 in num_levels steps."""
    variants: int = 8
    """Random courses per (type, level) (they differ for uneven ground)."""
    max_init_level: int = 4
    """Envs start on levels 0 .. max_init_level."""
    type_shares: tuple[int, ...] = (1, 1, 1, 1, 1)
    """Envs per terrain type (TERRAIN_TYPES order), in whole shares: (1, 1, 2, 1, 1) puts a third of the
    envs on platforms."""
    window_columns: int = 7
    """Columns placed around each robot (from window_behind metres behind the trunk: at least 0.86 m ahead).
    Every box is a broadphase pair with each robot geom at every substep, touched or not; the robots touch
    columns 0-5, and 7 steps bit for bit as 12 did (tests/test_descending.py)."""
    window_behind: float = 1.0
    half_width: float = 2.0
    """Lateral half-width of the walkway [m]; each column is two boxes, one per side of the centre line."""
    seam_overlap: float = 0.05
    """How far a box reaches under its neighbour across a seam [m]. Two flush boxes trap a foot on their shared
    face: once it sinks below the top, the side faces are the nearest and push it from both sides, so nothing
    holds it up (feet and calves stuck 2-6 cm deep on the seam); overlapped, the top is the nearest face. Each
    side's box reaches this far past the centre line under the other's (where the two tops differ, uneven
    ground, the higher one covers the band), and along x under a touching neighbour column at least as high
    (inside it: the terrain's shape is unchanged; reference.box_reach)."""
    box_half_height: float = 1.0
    pit_depth: float = 1.0
    """Height reported below the previous column's top where there is no box (gaps, off the walkway)."""
    promote_distance: float = 4.5
    """Promote a robot that got further than this from its start [m] (half a tile of 9 m)."""
    demote_fraction: float = 0.5
    """Demote one that covered less than this fraction of its commanded distance."""
    friction: float = 1.0
    seed: int = 0
    curriculum: bool = True
    fixed_course: tuple[tuple[float, float, float], ...] = ()
    """If given, every env walks this one course (columns: x start, left top, right top) and there is no
    curriculum: the experiments' courses (hiercpg.terrain.courses.course_from_segments)."""

    @classmethod
    def on_course(cls, columns: np.ndarray) -> CurriculumTerrainCfg:
        """Every env on this one course (columns (C, 3) of hiercpg.terrain.courses), no curriculum."""
        return cls(fixed_course=tuple(map(tuple, columns.tolist())), curriculum=False)

    def make(self, num_envs: int, device: str) -> CurriculumTerrain:
        return CurriculumTerrain(self, num_envs, device)

    @property
    def course_end(self) -> float:
        """x where the fixed course's last column ends [m] (inf without a fixed course)."""
        return self.fixed_course[-1][0] + self.courses.column_length if self.fixed_course else float("inf")


class CurriculumTerrain:
    """Per-env courses (type, level, variant), box placement, exact heights and the level curriculum."""

    def __init__(self, cfg: CurriculumTerrainCfg, num_envs: int, device: str) -> None:
        self.cfg = cfg
        self.num_envs = num_envs
        self.device = device
        if cfg.fixed_course:
            bank = np.array(cfg.fixed_course, dtype=np.float32)[None, None, None]
        else:
            bank = make_course_bank(cfg.courses, cfg.num_levels, cfg.variants, cfg.seed)
        self.bank = torch.from_numpy(bank).to(device)  # (types, levels, variants, C, 3)
        self._bank_flat = self.bank.flatten(0, 2).contiguous()  # (types * levels * variants, C, 3)
        num_types, num_levels, num_variants = bank.shape[:3]
        pattern = self._type_pattern(num_types)
        self.types = pattern[torch.arange(num_envs, device=device) % pattern.numel()]
        self.levels = torch.randint(0, min(cfg.max_init_level, num_levels - 1) + 1, (num_envs,), device=device)
        self.variants = torch.randint(0, num_variants, (num_envs,), device=device)
        self.course_ids = torch.zeros(num_envs, dtype=torch.int32, device=device)
        """Each env's course: its row in the flattened bank, (type, level, variant) in one index."""
        self._refresh_courses()
        c = cfg
        self._height_geometry = [c.courses.column_length, c.half_width, c.pit_depth, c.seam_overlap]
        self._box_geometry = [
            c.courses.column_length,
            c.window_behind,
            c.half_width,
            c.box_half_height,
            PARKED_Z,
            c.seam_overlap,
        ]
        self.env_origins_w = torch.zeros(num_envs, 3, device=device)
        self.env_origins_w[:, 0] = 0.5
        self._box_ids: torch.Tensor | None = None
        self._geom_xpos: torch.Tensor | None = None
        self._geom_size: torch.Tensor | None = None

    def _type_pattern(self, num_types: int) -> torch.Tensor:
        """Each type's index repeated by its share: env i is on type pattern[i % len(pattern)]."""
        shares = self.cfg.type_shares if num_types == len(TERRAIN_TYPES) else (1,) * num_types  # fixed course: 1
        if len(shares) != num_types or min(shares) < 0 or sum(shares) < 1:
            raise ValueError(f"type_shares needs {num_types} whole shares >= 0, not all 0 (got {shares})")
        types = torch.arange(num_types, device=self.device)
        return torch.repeat_interleave(types, torch.tensor(shares, device=self.device))

    # --------------------------------------------------------------------------------- model
    per_world_model_fields = ("geom_size",)
    """Model fields each world needs its own copy of: each box's length follows the column it is on."""

    def add_to_spec(self, spec: mujoco.MjSpec) -> None:
        """The box pool: 2 x window_columns static boxes (terrain: contype 1, conaffinity 0, group 0), sized for
        the longest reach (the broadphase bounds them by this size; place_boxes sets each world's own)."""
        c = self.cfg
        size = [c.courses.column_length / 2 + c.seam_overlap, (c.half_width + c.seam_overlap) / 2, c.box_half_height]
        for k in range(2 * c.window_columns):
            spec.worldbody.add_geom(
                name=f"terrain_box_{k}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=size,
                pos=[0.0, 0.0, PARKED_Z - 10.0 * k],
                contype=1,
                conaffinity=0,
                friction=[c.friction, 0.005, 0.0001],
                group=0,
                rgba=[0.62, 0.56, 0.46, 1.0] if k % 2 else [0.55, 0.5, 0.42, 1.0],
            )

    def bind(self, mj_model: mujoco.MjModel, geom_xpos: torch.Tensor, per_world: PerWorldFields) -> None:
        """Remember the pool's geom ids and the per-world geom_xpos and geom_size views (N, ngeom, 3) to write
        into; per_world(names) gives each world its own copy of model fields (Simulation.per_world_model_fields)."""
        ids = [
            mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_GEOM, f"terrain_box_{k}")
            for k in range(2 * self.cfg.window_columns)
        ]
        self._box_ids = torch.tensor(ids, dtype=torch.int32, device=self.device)
        self._geom_xpos = geom_xpos
        self._geom_size = per_world(self.per_world_model_fields)["geom_size"]

    # ------------------------------------------------------------------------------ geometry
    def _course_ids_of(self, types: torch.Tensor, levels: torch.Tensor, variants: torch.Tensor) -> torch.Tensor:
        _, num_levels, num_variants = self.bank.shape[:3]
        return ((types * num_levels + levels) * num_variants + variants).to(torch.int32)

    @property
    def columns(self) -> torch.Tensor:
        """Each env's course (N, C, 3): x start, top of the y >= 0 half, top of the y < 0 half (a copy)."""
        return self._bank_flat[self.course_ids.long()]

    def heights(self, points_xy: torch.Tensor) -> torch.Tensor:
        """Terrain height under world-frame points of each env: (N, P, 2) -> (N, P), or (N, 2) -> (N,).

        The top of the column a point falls in, or of the column before it where that one overlaps it and
        is higher (course stairs with treads other than one column); a pit where no box is. One kernel
        (hiercpg.terrain.kernels; hiercpg.terrain.reference.course_heights is the same in plain torch).
        """
        single = points_xy.dim() == 2
        points = points_xy.unsqueeze(1) if single else points_xy
        heights = kernels.course_heights(self._bank_flat, self.course_ids, points, self._height_geometry)
        return heights.squeeze(1) if single else heights

    def scan(self, qpos: torch.Tensor, points_b: torch.Tensor) -> torch.Tensor:
        """The height map (N, P) at scan points (P, 2) in each trunk's yaw frame, qpos (N, >= 7) (one kernel;
        in plain torch: reference.course_heights at reference.scan_points_w)."""
        return kernels.scan_heights(self._bank_flat, self.course_ids, qpos, points_b, self._height_geometry)

    def place_boxes(self, base_pos_w: torch.Tensor) -> None:
        """Move and size each world's box pool onto the window of its course around its robot (one kernel, no
        host sync; hiercpg.terrain.reference.box_positions is the same in plain torch)."""
        kernels.place_boxes(
            self._bank_flat,
            self.course_ids,
            base_pos_w,
            self._box_ids,
            self._geom_xpos,
            self._geom_size,
            self._box_geometry,
        )

    # ----------------------------------------------------------------------------- curriculum
    def reset(
        self, mask: torch.Tensor, distance: torch.Tensor, commanded_distance: torch.Tensor, update_curriculum: bool
    ) -> None:
        """legged_gym's rule at episode end, then a fresh course for the envs in mask."""
        c = self.cfg
        if c.curriculum and update_curriculum and not c.fixed_course:
            up = distance > c.promote_distance
            down = (distance < c.demote_fraction * commanded_distance) & ~up
            level = self.levels + up.long() - down.long()
            # Robots that solved the top level go to a random level, so the top rows never fill up.
            level = torch.where(level >= c.num_levels, torch.randint_like(level, 0, c.num_levels), level.clamp(min=0))
            self.levels[:] = torch.where(mask, level, self.levels)
        variants = torch.randint_like(self.variants, 0, self.bank.shape[2])
        self.variants[:] = torch.where(mask, variants, self.variants)
        self._refresh_courses()  # an index per env: the envs not in mask keep their (type, level, variant)

    def training_state(self) -> dict[str, torch.Tensor]:
        """The curriculum's progress: each env's type and level."""
        return {"types": self.types, "levels": self.levels}

    def load_training_state(self, state: dict[str, torch.Tensor]) -> None:
        """Restore levels saved by training_state(). With the same env count each env gets its own level
        back; otherwise each env draws a level from the saved envs of its terrain type."""
        types, levels = state["types"].to(self.device), state["levels"].to(self.device)
        if levels.shape[0] == self.num_envs and torch.equal(types, self.types):
            self.levels[:] = levels
        else:
            for t in range(int(self.types.max()) + 1):
                saved, mine = levels[types == t], self.types == t
                if saved.numel():
                    draw = torch.randint(0, saved.numel(), (int(mine.sum()),), device=self.device)
                    self.levels[mine] = saved[draw]
        self.levels.clamp_(0, self.cfg.num_levels - 1)
        self._refresh_courses()

    def pin(self, kind: str, level: int) -> None:
        """Put every env on one terrain type and level (play, inspection); the curriculum then moves them."""
        if kind not in TERRAIN_TYPES:
            raise ValueError(f"unknown terrain type '{kind}' (known: {', '.join(TERRAIN_TYPES)})")
        if not 0 <= level < self.cfg.num_levels:
            raise ValueError(f"level must be in 0..{self.cfg.num_levels - 1} (got {level})")
        self.types.fill_(TERRAIN_TYPES.index(kind))
        self.levels.fill_(level)
        self._refresh_courses()

    def _refresh_courses(self) -> None:
        """Every env's course from its (type, level, variant)."""
        self.course_ids[:] = self._course_ids_of(self.types, self.levels, self.variants)

    def describe(self, env: int) -> str:
        """A short label of one env's terrain (videos)."""
        if self.cfg.fixed_course:
            return "course"
        return f"{TERRAIN_TYPES[int(self.types[env])]} L{int(self.levels[env])}"

    def log(self) -> dict[str, torch.Tensor]:
        """Mean level and share on the top three rows, per type and overall (device tensors). Under legged_gym's
        rule a mastered type settles near mean level 6.0 with ~49 % on the top three rows of ten."""
        if self.cfg.fixed_course:
            return {}
        levels = self.levels.float()
        top = (self.levels >= self.cfg.num_levels - 3).float()
        stats = {}
        for t, name in enumerate(TERRAIN_TYPES):
            on_type = (self.types == t).float()
            count = on_type.sum().clamp(min=1.0)
            stats[f"Curriculum/level_{name}"] = (levels * on_type).sum() / count
            stats[f"Curriculum/top3_{name}"] = (top * on_type).sum() / count
        stats["Curriculum/share_top3_rows"] = top.mean()
        return stats

    def level_histogram(self) -> dict[str, list[int]]:
        """Envs on each level (0 .. num_levels - 1), per terrain type present (one host sync)."""
        if self.cfg.fixed_course:
            return {}
        counts = torch.zeros(len(TERRAIN_TYPES), self.cfg.num_levels, dtype=torch.long, device=self.device)
        counts.index_put_((self.types, self.levels), torch.ones_like(self.levels), accumulate=True)
        return {name: row for name, row in zip(TERRAIN_TYPES, counts.tolist(), strict=True) if sum(row)}
