"""The curriculum terrain's per-step work as two warp kernels, wrapped as torch custom ops.

`scan_heights` (the height map), `course_heights` (the fall test and the reset height) and `place_boxes`
(the box pool under each robot) used to be ~100 and ~20 small torch ops per call. Here each is one kernel launch that
reads its env's course straight out of the course bank by course id, so nothing per env is copied when a
course changes. As torch custom ops they run eagerly, inside the env's captured CUDA graphs (warp
launches on torch's current stream) and inside torch.compile'd blocks (hiercpg.sim.torch_ops).

hiercpg.terrain.reference holds the same two computations in plain torch: the readable definition the
kernels are tested against.
"""

from __future__ import annotations

import torch
import warp as wp

from hiercpg.sim.torch_ops import launch
from hiercpg.terrain.reference import TOUCH

# Forward-only kernels (nothing differentiates through them): no adjoint code, about half the compile.
wp.set_module_options({"enable_backward": False})

_BIG = 1.0e30


@wp.func
def _top_inside(
    bank: wp.array3d(dtype=float),
    course: int,
    column: int,
    x: float,
    y: float,
    length: float,
    half_width: float,
    overlap: float,
) -> float:
    """The column's top under (x, y), or -_BIG where the point is not on it: its y >= 0 half's box reaches
    `overlap` past the centre line under the y < 0 half's and the other way round; where both are, the higher."""
    start = bank[course, column, 0]
    top = float(-_BIG)
    if x >= start and x < start + length and wp.abs(y) < half_width:
        if y >= -overlap:
            top = bank[course, column, 1]
        if y < overlap:
            top = wp.max(top, bank[course, column, 2])
    return top


@wp.func
def _column_at(bank: wp.array3d(dtype=float), course: int, x: float) -> int:
    """Index of the last column starting at or before x (binary search; starts ascend, padding is +inf);
    -1 before the first."""
    lo = int(0)  # noqa: RUF046, UP018 (warp: a dynamic variable, reassigned in the loop)
    hi = bank.shape[1]
    while lo < hi:
        mid = (lo + hi) // 2
        if bank[course, mid, 0] <= x:
            lo = mid + 1
        else:
            hi = mid
    return lo - 1


@wp.func
def _height_at(
    bank: wp.array3d(dtype=float),
    course: int,
    x: float,
    y: float,
    length: float,
    half_width: float,
    pit_depth: float,
    overlap: float,
) -> float:
    """The ground under (x, y) on one course (hiercpg.terrain.reference.course_heights)."""
    column = wp.max(_column_at(bank, course, x), 0)
    previous = wp.max(column - 1, 0)
    # A stair tread other than one column long overlaps its neighbour: the higher box is the ground.
    top = wp.max(
        _top_inside(bank, course, column, x, y, length, half_width, overlap),
        _top_inside(bank, course, previous, x, y, length, half_width, overlap),
    )
    if top <= -_BIG:
        top = wp.max(bank[course, column, 1], bank[course, column, 2]) - pit_depth
    return top


@wp.kernel
def _course_heights_kernel(
    bank: wp.array3d(dtype=float),
    course_ids: wp.array(dtype=wp.int32),
    points: wp.array3d(dtype=float),
    length: float,
    half_width: float,
    pit_depth: float,
    overlap: float,
    heights: wp.array2d(dtype=float),
):
    env, p = wp.tid()
    heights[env, p] = _height_at(
        bank, course_ids[env], points[env, p, 0], points[env, p, 1], length, half_width, pit_depth, overlap
    )


@wp.kernel
def _scan_kernel(
    bank: wp.array3d(dtype=float),
    course_ids: wp.array(dtype=wp.int32),
    qpos: wp.array2d(dtype=float),
    points_b: wp.array2d(dtype=float),
    length: float,
    half_width: float,
    pit_depth: float,
    overlap: float,
    heights: wp.array2d(dtype=float),
):
    env, p = wp.tid()
    w, x, y, z = qpos[env, 3], qpos[env, 4], qpos[env, 5], qpos[env, 6]
    yaw = wp.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    c, s = wp.cos(yaw), wp.sin(yaw)
    px, py = points_b[p, 0], points_b[p, 1]
    wx = qpos[env, 0] + (c * px - s * py)
    wy = qpos[env, 1] + (s * px + c * py)
    heights[env, p] = _height_at(bank, course_ids[env], wx, wy, length, half_width, pit_depth, overlap)


@wp.func
def _reach(
    bank: wp.array3d(dtype=float), course: int, column: int, side: int, length: float, overlap: float
) -> wp.vec2:
    """How far the box of one column side reaches back and forward under its neighbours [m]: up to `overlap`
    under a touching neighbour at least as high (inside it, so the union of the boxes is unchanged), not into
    a gap and not over lower ground."""
    start = bank[course, column, 0]
    top = bank[course, column, 1 + side]
    back = float(0.0)  # noqa: UP018 (warp: a dynamic variable, reassigned below)
    forward = float(0.0)  # noqa: UP018
    if column > 0:
        previous = bank[course, column - 1, 0]
        if previous + length >= start - TOUCH and bank[course, column - 1, 1 + side] >= top:
            back = wp.clamp(start - previous, 0.0, overlap)
    if column + 1 < bank.shape[1]:
        following = bank[course, column + 1, 0]
        if following <= start + length + TOUCH and bank[course, column + 1, 1 + side] >= top:
            forward = wp.clamp(following - start, 0.0, overlap)
    return wp.vec2(back, forward)


@wp.kernel
def _place_boxes_kernel(
    bank: wp.array3d(dtype=float),
    course_ids: wp.array(dtype=wp.int32),
    base_pos_w: wp.array2d(dtype=float),
    box_ids: wp.array(dtype=wp.int32),
    length: float,
    window_behind: float,
    half_width: float,
    box_half_height: float,
    parked_z: float,
    overlap: float,
    geom_xpos: wp.array3d(dtype=float),
    geom_size: wp.array3d(dtype=float),
):
    env, slot = wp.tid()
    window = box_ids.shape[0] // 2
    course = course_ids[env]
    first = wp.max(_column_at(bank, course, base_pos_w[env, 0] - window_behind), 0)
    column = wp.min(first + slot, bank.shape[1] - 1)
    start = bank[course, column, 0]
    valid = start < _BIG  # padding columns start at +inf: park their boxes
    for side in range(2):
        geom = box_ids[slot + side * window]
        cx = float(0.0)  # noqa: UP018 (warp: a dynamic variable, reassigned below)
        half_length = 0.5 * length
        z = parked_z
        if valid:
            reach = _reach(bank, course, column, side, length, overlap)
            cx = start + 0.5 * (length + reach[1] - reach[0])
            half_length = 0.5 * (length + reach[0] + reach[1])
            z = bank[course, column, 1 + side] - box_half_height
        geom_xpos[env, geom, 0] = cx
        geom_xpos[env, geom, 1] = 0.5 * (half_width - overlap) * (1.0 - 2.0 * float(side))
        geom_xpos[env, geom, 2] = z
        geom_size[env, geom, 0] = half_length
        geom_size[env, geom, 1] = 0.5 * (half_width + overlap)
        geom_size[env, geom, 2] = box_half_height


@torch.library.custom_op("hiercpg::course_heights", mutates_args=())
def course_heights(
    bank: torch.Tensor, course_ids: torch.Tensor, points_xy: torch.Tensor, geometry: list[float]
) -> torch.Tensor:
    """Terrain heights (N, P) under world-frame points (N, P, 2) of each env's course.

    bank: (K, C, 3) float32 courses (x start, left top, right top; padded with +inf), course_ids: (N,) int32,
    geometry: [column_length, half_width, pit_depth, seam_overlap].
    """
    heights = torch.empty(points_xy.shape[:2], dtype=torch.float32, device=points_xy.device)
    if heights.numel():
        inputs = [bank, course_ids, points_xy.float().contiguous(), *geometry, heights]
        launch(_course_heights_kernel, tuple(heights.shape), inputs, points_xy.device)
    return heights


@course_heights.register_fake
def _(bank: torch.Tensor, course_ids: torch.Tensor, points_xy: torch.Tensor, geometry: list[float]) -> torch.Tensor:
    return points_xy.new_empty(points_xy.shape[:2])


@torch.library.custom_op("hiercpg::scan_heights", mutates_args=())
def scan_heights(
    bank: torch.Tensor, course_ids: torch.Tensor, qpos: torch.Tensor, points_b: torch.Tensor, geometry: list[float]
) -> torch.Tensor:
    """The height map (N, P): terrain heights at scan points (P, 2) given in the trunk's yaw frame, around each
    free-base robot (qpos (N, >= 7): position, quaternion wxyz). geometry as in course_heights."""
    heights = torch.empty(qpos.shape[0], points_b.shape[0], dtype=torch.float32, device=qpos.device)
    inputs = [bank, course_ids, qpos.float().contiguous(), points_b.float().contiguous(), *geometry, heights]
    launch(_scan_kernel, tuple(heights.shape), inputs, qpos.device)
    return heights


@scan_heights.register_fake
def _(bank: torch.Tensor, course_ids: torch.Tensor, qpos: torch.Tensor, points_b: torch.Tensor, geometry: list[float]):
    return qpos.new_empty(qpos.shape[0], points_b.shape[0])


@torch.library.custom_op("hiercpg::place_boxes", mutates_args=("geom_xpos", "geom_size"))
def place_boxes(
    bank: torch.Tensor,
    course_ids: torch.Tensor,
    base_pos_w: torch.Tensor,
    box_ids: torch.Tensor,
    geom_xpos: torch.Tensor,
    geom_size: torch.Tensor,
    geometry: list[float],
) -> None:
    """Write each env's box pool into geom_xpos and geom_size (N, ngeom, 3): box_ids (2W,) int32, left halves
    first.

    geometry: [column_length, window_behind, half_width, box_half_height, parked_z, seam_overlap].
    """
    inputs = [bank, course_ids, base_pos_w.float().contiguous(), box_ids, *geometry, geom_xpos, geom_size]
    launch(_place_boxes_kernel, (base_pos_w.shape[0], box_ids.shape[0] // 2), inputs, base_pos_w.device)
