"""The terrain's warp kernels (what the env runs) against the plain-torch reference, on random states."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hiercpg.terrain import CurriculumTerrainCfg, reference
from hiercpg.terrain.courses import course_from_segments
from hiercpg.terrain.curriculum import PARKED_Z

NUM_ENVS = 40


def random_terrain(cfg: CurriculumTerrainCfg, seed: int):
    """A terrain whose envs sit on random types, levels and variants."""
    torch.manual_seed(seed)
    terrain = cfg.make(NUM_ENVS, "cpu")
    num_types, num_levels, num_variants = terrain.bank.shape[:3]
    terrain.types[:] = torch.randint(0, num_types, (NUM_ENVS,))
    terrain.levels[:] = torch.randint(0, num_levels, (NUM_ENVS,))
    terrain.variants[:] = torch.randint(0, num_variants, (NUM_ENVS,))
    terrain._refresh_courses()
    return terrain


def attach_pool(terrain, ngeom: int, box_ids: torch.Tensor, fill: float = 0.0) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-world geom_xpos and geom_size arrays (N, ngeom, 3) for place_boxes to write the pool box_ids into."""
    device = terrain.device
    geom_xpos = torch.full((NUM_ENVS, ngeom, 3), fill, device=device)
    geom_size = torch.full((NUM_ENVS, ngeom, 3), fill, device=device)
    terrain._box_ids = box_ids.to(device=device, dtype=torch.int32)
    terrain._geom_xpos, terrain._geom_size = geom_xpos, geom_size
    return geom_xpos, geom_size


def reference_heights(terrain, points: torch.Tensor) -> torch.Tensor:
    c = terrain.cfg
    return reference.course_heights(
        terrain.columns, points, c.courses.column_length, c.half_width, c.pit_depth, c.seam_overlap
    )


NARROW_TREADS = tuple(
    map(
        tuple,
        course_from_segments(
            [
                {"type": "flat", "length": 1.0},
                {"type": "stairs_up", "step_height": 0.1, "step_width": 0.2, "steps": 4},
                {"type": "gap", "width": 0.3},
                {"type": "stairs_down", "step_height": 0.1, "step_width": 0.45, "steps": 3},
                {"type": "uneven", "amplitude": 0.05, "length": 1.0},
            ],
            0.31,
            np.random.default_rng(0),
        )[0].tolist(),
    )
)


@pytest.mark.parametrize("cfg", [CurriculumTerrainCfg(), CurriculumTerrainCfg(fixed_course=NARROW_TREADS)])
def test_height_kernel_equals_the_reference(cfg: CurriculumTerrainCfg) -> None:
    terrain = random_terrain(cfg, seed=1)
    # Before the start, along and past the course's end, on and off the walkway (y beyond half_width).
    points = torch.rand(NUM_ENVS, 300, 2) * torch.tensor([52.0, 6.0]) - torch.tensor([2.0, 3.0])
    points[:, :20, 0] = torch.tensor(NARROW_TREADS)[:, 0].repeat(2)[:20]  # exactly on column starts
    heights = terrain.heights(points)
    assert heights.shape == (NUM_ENVS, 300)
    assert torch.equal(heights, reference_heights(terrain, points))
    single = terrain.heights(points[:, 7])  # (N, 2) -> (N,): the fall test's and the reset's form
    assert torch.equal(single, heights[:, 7])


def test_scan_kernel_equals_the_reference_height_map() -> None:
    """The height map: scan points in each trunk's yaw frame, rotated and moved onto the course, one kernel."""
    from hiercpg.math import quat_from_euler
    from hiercpg.terrain import FlatTerrainCfg

    terrain = random_terrain(CurriculumTerrainCfg(), seed=6)
    g = torch.Generator().manual_seed(6)
    angles = (0.2 * torch.randn(NUM_ENVS, 2, generator=g), 6.0 * torch.rand(NUM_ENVS, generator=g) - 3.0)
    quat = quat_from_euler(angles[0][:, 0], angles[0][:, 1], angles[1])
    base = torch.rand(NUM_ENVS, 3, generator=g) * torch.tensor([44.0, 1.0, 0.5])
    qpos = torch.cat([base, quat, torch.zeros(NUM_ENVS, 12)], dim=1)
    points_b = torch.cartesian_prod(torch.linspace(-0.8, 0.8, 17), torch.linspace(-0.5, 0.5, 11))
    heights = terrain.scan(qpos, points_b)
    assert heights.shape == (NUM_ENVS, 17 * 11)
    expected = reference_heights(terrain, reference.scan_points_w(qpos, points_b))
    assert torch.allclose(heights, expected, atol=1e-6)
    flat = FlatTerrainCfg().make(NUM_ENVS, "cpu")
    assert torch.equal(flat.scan(qpos, points_b), torch.zeros(NUM_ENVS, 17 * 11))


def test_box_kernel_equals_the_reference_and_touches_only_the_pool() -> None:
    cfg = CurriculumTerrainCfg()
    terrain = random_terrain(cfg, seed=2)
    ngeom, box_ids = 40, torch.arange(5, 5 + 2 * cfg.window_columns)
    geom_xpos, geom_size = attach_pool(terrain, ngeom, box_ids, fill=7.0)
    base = torch.rand(NUM_ENVS, 3) * torch.tensor([48.0, 1.0, 1.0]) - torch.tensor([1.0, 0.5, 0.0])
    base[0, 0] = cfg.courses.course_length + 1.0  # one robot past its course's end
    terrain.place_boxes(base)
    expected, sizes = reference.box_positions(
        terrain.columns,
        base,
        cfg.window_columns,
        cfg.courses.column_length,
        cfg.window_behind,
        cfg.half_width,
        cfg.box_half_height,
        PARKED_Z,
        cfg.seam_overlap,
    )
    assert torch.equal(geom_xpos[:, box_ids], expected)
    assert torch.equal(geom_size[:, box_ids], sizes)
    assert (expected[..., 2] == PARKED_Z).any()  # the test reached past a course's end
    assert (sizes[..., 0] > cfg.courses.column_length / 2).any()  # and boxes that reach under a neighbour
    others = torch.ones(ngeom, dtype=torch.bool)
    others[box_ids] = False
    assert torch.all(geom_xpos[:, others] == 7.0) and torch.all(geom_size[:, others] == 7.0)


def test_a_reset_changes_only_the_reset_envs_courses() -> None:
    terrain = random_terrain(CurriculumTerrainCfg(), seed=3)
    before = terrain.columns.clone()
    mask = torch.zeros(NUM_ENVS, dtype=torch.bool)
    mask[::3] = True
    distance = torch.full((NUM_ENVS,), 10.0)  # every robot walked far: promoted where reset
    terrain.reset(mask, distance, distance, update_curriculum=True)
    assert torch.equal(terrain.columns[~mask], before[~mask])
    expected = terrain.bank[terrain.types, terrain.levels, terrain.variants]
    assert torch.equal(terrain.columns, expected)


def test_kernels_compile_without_graph_breaks() -> None:
    """As custom ops the kernels sit inside a torch.compile'd block (fullgraph: a break would raise)."""
    cfg = CurriculumTerrainCfg()
    terrain = random_terrain(cfg, seed=4)
    geom_xpos, _ = attach_pool(terrain, 30, torch.arange(2 * cfg.window_columns))
    points = torch.rand(NUM_ENVS, 50, 2) * 10.0

    def block(points: torch.Tensor) -> torch.Tensor:
        terrain.place_boxes(torch.cat([points[:, 0], torch.ones(NUM_ENVS, 1)], dim=1))
        return terrain.heights(points) + 1.0

    compiled = torch.compile(block, fullgraph=True, backend="aot_eager")
    heights = compiled(points)
    assert torch.equal(heights, reference_heights(terrain, points) + 1.0)
    assert geom_xpos.abs().sum() > 0  # the mutation happened inside the compiled block


@pytest.mark.gpu
def test_kernels_on_cuda_match_the_reference_eagerly_and_inside_a_captured_graph() -> None:
    from hiercpg.sim import TorchGraph

    cfg = CurriculumTerrainCfg()
    torch.manual_seed(5)
    terrain = cfg.make(NUM_ENVS, "cuda")
    terrain.levels[:] = torch.randint(0, cfg.num_levels, (NUM_ENVS,), device="cuda")
    terrain._refresh_courses()
    geom_xpos, geom_size = attach_pool(terrain, 30, torch.arange(2 * cfg.window_columns))
    points = torch.zeros(NUM_ENVS, 50, 2, device="cuda")

    def block() -> torch.Tensor:
        terrain.place_boxes(torch.cat([points[:, 0], torch.ones(NUM_ENVS, 1, device="cuda")], dim=1))
        return terrain.heights(points)

    # CUDA graphs are captured on a side stream (the env's torch runs on warp's stream); kernels follow it.
    with torch.cuda.stream(torch.cuda.Stream()):
        graph = TorchGraph(block, enabled=True)
        for _ in range(4):  # eager warm-up, capture, then replays of fresh inputs written in place
            points.copy_(torch.rand(NUM_ENVS, 50, 2, device="cuda") * 20.0 - 1.0)
            heights = graph()
            torch.cuda.synchronize()
            assert torch.equal(heights, reference_heights(terrain, points))
            base = torch.cat([points[:, 0], torch.ones(NUM_ENVS, 1, device="cuda")], dim=1)
            c = terrain.cfg
            expected, sizes = reference.box_positions(
                terrain.columns, base, c.window_columns, c.courses.column_length, c.window_behind, c.half_width,
                c.box_half_height, PARKED_Z, c.seam_overlap,
            )  # fmt: skip
            assert torch.equal(geom_xpos[:, : 2 * c.window_columns], expected)
            assert torch.equal(geom_size[:, : 2 * c.window_columns], sizes)
        assert graph.captured
