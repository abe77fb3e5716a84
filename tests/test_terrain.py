"""Curriculum terrain: course geometry per type and level, exact heights vs MuJoCo ray casts, curriculum rules."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
import torch

from hiercpg import A1_XML
from hiercpg.terrain import TERRAIN_TYPES, CourseCfg, CurriculumTerrainCfg, make_course, reference
from hiercpg.terrain.curriculum import PARKED_Z

CFG = CourseCfg()


def course(kind: str, difficulty: float, seed: int = 0) -> np.ndarray:
    return make_course(kind, difficulty, CFG, np.random.default_rng(seed))


@pytest.mark.parametrize("difficulty", [0.0, 0.5, 1.0])
def test_stairs_have_the_step_width_and_height_of_their_level(difficulty: float) -> None:
    rise = CFG.step_height[0] + (CFG.step_height[1] - CFG.step_height[0]) * difficulty
    for kind, sign in (("stairs_up", 1.0), ("stairs_down", -1.0)):
        columns = course(kind, difficulty)
        assert np.allclose(np.diff(columns[:, 0]), CFG.column_length)  # contiguous 0.31 m treads
        steps = np.diff(columns[:, 1])
        risers = np.abs(steps) > 1e-6
        assert np.allclose(steps[risers], sign * rise, atol=1e-6)
        # Flights of num_steps risers, landings of landing_columns treads, to the end of the course.
        flight = [True] * CFG.num_steps + [False] * CFG.landing_columns
        start = int(CFG.start_length / CFG.column_length) - 1
        pattern = np.resize(flight, len(risers) - start)
        assert np.array_equal(risers[start:], pattern) and not risers[:start].any()
        assert risers.mean() > 0.5  # most of the course is steps
        assert np.allclose(columns[:, 1], columns[:, 2])  # level across the walkway
    assert course("stairs_up", 1.0)[:, 1].max() > 10 * 0.18


def test_gap_widths_follow_the_level() -> None:
    for difficulty, width in ((0.0, 0.05), (0.5, 0.275), (1.0, 0.5)):
        starts = course("gaps", difficulty)[:, 0]
        spacing = np.diff(starts)
        gaps = spacing[spacing > CFG.column_length + 1e-6] - CFG.column_length
        assert len(gaps) > 10 and np.allclose(gaps, width, atol=1e-5)


def test_platform_heights_and_uneven_amplitude() -> None:
    assert course("platforms", 1.0)[:, 1].max() == pytest.approx(0.5)
    assert course("platforms", 0.0)[:, 1].max() == pytest.approx(0.05)
    uneven = course("uneven", 1.0, seed=3)[:, 1:]
    assert np.abs(uneven).max() <= 0.10 + 1e-9 and uneven.std() > 0.03
    assert not np.allclose(uneven[:, 0], uneven[:, 1])  # left and right halves differ
    assert np.abs(course("uneven", 0.0)[:, 1:]).max() <= 0.02 + 1e-9
    for kind in TERRAIN_TYPES:  # every course starts flat at its start height and covers the whole length
        columns = course(kind, 1.0)
        assert columns[-1, 0] + CFG.column_length >= CFG.course_length - 1e-6
        assert np.allclose(columns[:4, 1], columns[0, 1])


def assert_heights_match_ray_casts(terrain, num_envs: int, base_x: list[float], seed: int) -> None:
    """For env k with its robot at base_x[k]: place the box pool, then compare heights() at random points
    around it, within the reach the pool covers (window_behind behind the trunk, at least window_columns - 1
    columns less window_behind ahead of it), with MuJoCo ray casts onto the placed boxes."""
    spec = mujoco.MjSpec.from_file(str(A1_XML))
    terrain.add_to_spec(spec)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)  # box orientations; positions come from place_boxes below
    ids = [model.geom(f"terrain_box_{k}").id for k in range(2 * terrain.cfg.window_columns)]
    geom_xpos = torch.zeros(num_envs, model.ngeom, 3)
    geom_size = torch.from_numpy(model.geom_size).float().expand(num_envs, -1, -1).clone()
    terrain.bind(model, geom_xpos, lambda names: {"geom_size": geom_size})
    rng = np.random.default_rng(seed)
    c = terrain.cfg
    ahead = (c.window_columns - 1) * c.courses.column_length - c.window_behind
    robot_group = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)  # rays see group 0 (terrain) only
    for env in range(num_envs):
        base = torch.tensor([[base_x[env], 0.0, 1.0]]).expand(num_envs, 3).contiguous()
        terrain.place_boxes(base)
        data.geom_xpos[ids] = geom_xpos[env, ids].numpy()
        model.geom_size[ids] = geom_size[env, ids].numpy()
        points = torch.tensor(
            np.column_stack([base_x[env] + rng.uniform(-c.window_behind, ahead, 60), rng.uniform(-1.0, 1.0, 60)]),
            dtype=torch.float32,
        )
        expected = terrain.heights(points.unsqueeze(0).expand(num_envs, -1, -1))[env].numpy()
        geomid = np.zeros(1, dtype=np.int32)
        for (x, y), h in zip(points.numpy(), expected, strict=True):
            dist = mujoco.mj_ray(
                model, data, np.array([x, y, 5.0]), np.array([0.0, 0.0, -1.0]), robot_group, 1, -1, geomid
            )
            if dist < 0:  # nothing below: a gap or beyond the walkway, reported as a pit
                assert h < terrain.columns[env, :, 1:].max().item()
            else:
                assert 5.0 - dist == pytest.approx(h, abs=1e-4), (env, x, y)


def test_heights_agree_with_mujoco_ray_casts() -> None:
    cfg = dataclasses.replace(CurriculumTerrainCfg(), max_init_level=9)
    rng = np.random.default_rng(1)
    assert_heights_match_ray_casts(cfg.make(5, "cpu"), 5, list(rng.uniform(0.5, 6.0, 5)), seed=1)  # env per type


def test_curriculum_promotes_demotes_and_wraps() -> None:
    cfg = dataclasses.replace(CurriculumTerrainCfg(), max_init_level=0)
    terrain = cfg.make(6, "cpu")
    terrain.levels[:] = torch.tensor([0, 3, 3, 9, 5, 5])
    distance = torch.tensor([5.0, 5.0, 1.0, 6.0, 3.0, 9.0])
    commanded = torch.full((6,), 10.0)  # demote below 5 m unless promoted
    mask = torch.tensor([True, True, True, True, True, False])
    terrain.reset(mask, distance, commanded, update_curriculum=True)
    levels = terrain.levels.tolist()
    assert levels[0] == 1 and levels[1] == 4  # walked more than half a tile: up
    assert levels[2] == 2 and levels[4] == 4  # walked less than half the commanded distance: down
    assert 0 <= levels[3] < cfg.num_levels  # solved the top level: sent to a random level
    assert levels[5] == 5  # not resetting: unchanged
    assert torch.equal(terrain.columns[1], terrain.bank[terrain.types[1], 4, terrain.variants[1]])
    stats = terrain.log()
    per_type = {f"Curriculum/{stat}_{t}" for t in TERRAIN_TYPES for stat in ("level", "top3")}
    assert set(stats) == per_type | {"Curriculum/share_top3_rows"}


def test_per_type_level_statistics_and_histogram() -> None:
    terrain = CurriculumTerrainCfg(max_init_level=0).make(10, "cpu")  # types 0..4, twice
    terrain.levels[:] = torch.tensor([9, 1, 8, 0, 0, 7, 1, 2, 0, 0])
    stats = terrain.log()
    assert stats["Curriculum/level_stairs_up"] == pytest.approx(8.0)  # envs 0 and 5: levels 9 and 7
    assert stats["Curriculum/top3_stairs_up"] == pytest.approx(1.0)
    assert stats["Curriculum/top3_platforms"] == pytest.approx(0.5)  # envs 2 and 7: levels 8 and 2
    assert stats["Curriculum/share_top3_rows"] == pytest.approx(0.3)
    histogram = terrain.level_histogram()
    assert histogram["stairs_up"] == [0, 0, 0, 0, 0, 0, 0, 1, 0, 1]
    assert histogram["platforms"] == [0, 0, 1, 0, 0, 0, 0, 0, 1, 0]
    assert sum(map(sum, histogram.values())) == 10


def test_type_shares_put_more_envs_on_one_type() -> None:
    terrain = CurriculumTerrainCfg(type_shares=(1, 1, 2, 1, 1)).make(600, "cpu")
    counts = torch.bincount(terrain.types, minlength=len(TERRAIN_TYPES)).tolist()
    assert counts == [100, 100, 200, 100, 100]
    with pytest.raises(ValueError, match="type_shares"):
        CurriculumTerrainCfg(type_shares=(1, 1)).make(4, "cpu")


def test_difficulty_sizes_per_level() -> None:
    # Ten sizes, one per level of ten: level k gets the k-th size; two sizes are a linear ramp.
    heights = (0.05, 0.12, 0.19, 0.25, 0.29, 0.33, 0.37, 0.41, 0.45, 0.50)
    cfg = dataclasses.replace(CFG, platform_height=heights, platform_columns=4)
    for level, height in enumerate(heights):
        columns = make_course("platforms", level / 9, cfg, np.random.default_rng(0))
        assert columns[:, 1].max() == pytest.approx(height)
        tops = columns[:, 1] > 1e-6
        assert tops[np.argmax(tops) :][:5].tolist() == [True] * 4 + [False]  # a 4-column (1.24 m) platform
    ramp = make_course("gaps", 0.5, CFG, np.random.default_rng(0))
    gaps = np.diff(ramp[:, 0]) - CFG.column_length
    assert gaps.max() == pytest.approx(0.275)  # halfway from 0.05 to 0.50


def test_initial_levels_are_capped() -> None:
    terrain = dataclasses.replace(CurriculumTerrainCfg(), max_init_level=2).make(200, "cpu")
    assert terrain.levels.max() <= 2 and terrain.levels.min() >= 0
    assert set(terrain.types.tolist()) == set(range(len(TERRAIN_TYPES)))


@pytest.mark.parametrize("width", [0.2, 0.31, 0.45, 0.7])
def test_course_stairs_take_any_tread_width(width: float) -> None:
    from hiercpg.terrain.courses import course_from_segments

    segments = [
        {"type": "flat", "length": 1.24},
        {"type": "stairs_up", "step_height": 0.1, "step_width": width, "steps": 3},
        {"type": "flat", "length": 1.24},
        {"type": "stairs_down", "step_height": 0.1, "step_width": width, "steps": 3},
        {"type": "flat", "length": 1.24},
    ]
    columns, spans = course_from_segments(segments, 0.31, np.random.default_rng(0))
    assert np.all(np.diff(columns[:, 0]) > 0)  # sorted, as the height query needs
    cfg = CurriculumTerrainCfg(fixed_course=tuple(map(tuple, columns.tolist())), curriculum=False)
    terrain = cfg.make(1, "cpu")
    up, down = spans[1], spans[3]
    assert up[2] - up[1] == pytest.approx(3 * width) and down[2] - down[1] == pytest.approx(3 * width)
    # The middle of every tread has its step's height; just before and after a riser, the two heights.
    xs, expected = [], []
    for k in range(3):
        xs += [up[1] + (k + 0.5) * width, down[1] + (k + 0.5) * width]
        expected += [0.1 * (k + 1), 0.3 - 0.1 * (k + 1)]
    xs += [up[1] - 0.01, up[1] + 0.01, down[1] + width - 0.01, down[1] + width + 0.01]
    expected += [0.0, 0.1, 0.2, 0.1]
    points = torch.tensor([[[x, 0.3] for x in xs]], dtype=torch.float32)
    assert torch.allclose(terrain.heights(points)[0], torch.tensor(expected), atol=1e-5)
    assert_heights_match_ray_casts(terrain, 1, [up[1] - 0.3], seed=2)
    assert_heights_match_ray_casts(cfg.make(1, "cpu"), 1, [down[1] - 0.3], seed=3)


def test_pinning_every_env_to_one_tile() -> None:
    terrain = CurriculumTerrainCfg().make(6, "cpu")
    terrain.pin("gaps", 7)
    assert (terrain.types == TERRAIN_TYPES.index("gaps")).all() and (terrain.levels == 7).all()
    assert torch.equal(terrain.columns, terrain.bank[terrain.types, terrain.levels, terrain.variants])
    assert terrain.describe(0) == "gaps L7"
    with pytest.raises(ValueError, match="unknown terrain type 'pits'"):
        terrain.pin("pits", 1)
    with pytest.raises(ValueError, match=r"level must be in 0\.\.9"):
        terrain.pin("gaps", 10)


def settle_foot(columns: tuple, seam_overlap: float, foot_xyz: tuple[float, float, float]) -> tuple[float, float]:
    """A foot sphere (radius 2 cm, 5 kg) dropped from foot_xyz onto the boxes of a course, 0.5 s of C MuJoCo
    (MuJoCo Warp's collider does the same): its height then, and the terrain height under it."""
    cfg = CurriculumTerrainCfg(fixed_course=columns, seam_overlap=seam_overlap)
    terrain = cfg.make(1, "cpu")
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.001
    terrain.add_to_spec(spec)
    c = cfg
    centres, sizes = reference.box_positions(
        terrain.columns, torch.tensor([[foot_xyz[0], 0.0, 0.3]]), c.window_columns, c.courses.column_length,
        c.window_behind, c.half_width, c.box_half_height, PARKED_Z, c.seam_overlap,
    )  # fmt: skip
    for k, (centre, size) in enumerate(zip(centres[0].tolist(), sizes[0].tolist(), strict=True)):
        spec.geom(f"terrain_box_{k}").pos = centre  # before compiling: C MuJoCo bounds the static geoms then
        spec.geom(f"terrain_box_{k}").size = size
    foot = spec.worldbody.add_body(pos=list(foot_xyz))
    foot.add_freejoint()
    foot.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.02, 0, 0], mass=5.0, contype=0, conaffinity=1)
    model = spec.compile()
    data = mujoco.MjData(model)
    for _ in range(500):
        mujoco.mj_step(model, data)
    assert data.ncon > 0
    return float(data.qpos[2]), float(terrain.heights(torch.from_numpy(data.qpos[None, :2]).float())[0])


FLAT = ((0.0, 0.0, 0.0), (0.31, 0.0, 0.0), (0.62, 0.0, 0.0))
SEAMS = {
    "the centre line": (FLAT, (0.45, 0.001, -0.005)),
    "two columns of one height": (FLAT, (0.311, 1.0, -0.005)),
}


@pytest.mark.parametrize("seam", SEAMS)
@pytest.mark.parametrize("seam_overlap, trapped", [(CurriculumTerrainCfg.seam_overlap, False), (0.0, True)])
def test_a_foot_pressed_into_a_seam_is_pushed_back_onto_the_top(seam: str, seam_overlap: float, trapped: bool) -> None:
    """A foot sphere whose centre went 5 mm below the top on a seam (where two boxes meet): with the boxes
    reaching under each other the top holds it up again; with flush boxes (the control) the two side faces push
    it from both sides, friction holds it and it stays sunk."""
    columns, foot = SEAMS[seam]
    z, ground = settle_foot(columns, seam_overlap, foot)
    assert ground == 0.0
    if trapped:
        assert -0.05 < z < -0.002
    else:
        assert z > 0.017  # resting on the top (radius 0.02, soft contact)


def test_boxes_reach_only_under_touching_neighbours_at_least_as_high() -> None:
    """Back and forward reach per column (left side): flush same height, a step up (the lower reaches under the
    higher, not the other way), a gap (no reach), a peak (none; its lower neighbours reach under it), overlapping
    boxes (no further than the next box's start), the last column (none)."""
    d = CurriculumTerrainCfg.seam_overlap
    columns = torch.tensor(
        [[[0.0, 0.0, 0.0], [0.31, 0.0, 0.0], [0.62, 0.1, 0.0], [0.93, 0.1, 0.0], [1.5, 0.1, 0.0],
          [1.81, 0.2, 0.0], [2.12, 0.1, 0.0], [2.14, 0.1, 0.0]]]
    )  # fmt: skip
    reach = reference.box_reach(columns, 0.31, d)[0, :, 0]  # (C, back/forward) of the left side
    expected = [[0, d], [d, d], [0, d], [d, 0], [0, d], [0, 0], [d, 0.02], [0.02, 0]]
    assert torch.allclose(reach, torch.tensor(expected), atol=1e-6)


def test_the_higher_side_covers_the_seam_overlap() -> None:
    """Where a column's two sides differ (uneven ground), the band of the overlap reports the higher top, as
    the boxes that collide there do; outside it each side its own."""
    cfg = CurriculumTerrainCfg(fixed_course=((0.0, 0.10, -0.05), (0.31, -0.02, 0.07)))
    terrain = cfg.make(1, "cpu")
    inside, outside = 0.9 * cfg.seam_overlap, 1.1 * cfg.seam_overlap
    points = torch.tensor([[[0.1, outside], [0.1, inside], [0.1, -inside], [0.1, -outside], [0.4, inside]]])
    assert torch.allclose(terrain.heights(points)[0], torch.tensor([0.10, 0.10, 0.10, -0.05, 0.07]))
