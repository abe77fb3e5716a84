"""The curriculum terrain's height query and box placement in plain torch: the readable definition that
the warp kernels in hiercpg.terrain.kernels (what the env runs) are tested against."""

from __future__ import annotations

import torch

from hiercpg.math import quat_to_euler, yaw_rotate


def column_index(columns: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    """Index (N, P) of the last column starting at or before x (N, P); -1 before the first."""
    return torch.searchsorted(columns[..., 0].contiguous(), x.contiguous(), right=True) - 1


def course_heights(
    columns: torch.Tensor,
    points_xy: torch.Tensor,
    length: float,
    half_width: float,
    pit_depth: float,
    seam_overlap: float,
) -> torch.Tensor:
    """Heights (N, P) under points (N, P, 2) of courses (N, C, 3): the top of the column a point falls in,
    or of the column before it where that one overlaps it and is higher (stair treads other than one
    column); a pit `pit_depth` below the column where no box is (gaps, off the walkway). A column's y >= 0
    box reaches `seam_overlap` past the centre line and so does its y < 0 box: there the higher top."""
    x, y = points_xy[..., 0], points_xy[..., 1]
    index = column_index(columns, x).clamp(min=0)
    on_walkway = y.abs() < half_width
    column, previous = (
        torch.gather(columns, 1, i.unsqueeze(-1).expand(*i.shape, 3)) for i in (index, (index - 1).clamp(min=0))
    )

    def top_where_inside(c: torch.Tensor) -> torch.Tensor:
        inside = (x >= c[..., 0]) & (x < c[..., 0] + length) & on_walkway
        left = torch.where(y >= -seam_overlap, c[..., 1], -torch.inf)
        right = torch.where(y < seam_overlap, c[..., 2], -torch.inf)
        return torch.where(inside, torch.maximum(left, right), -torch.inf)

    heights = torch.maximum(top_where_inside(column), top_where_inside(previous))
    pit = torch.maximum(column[..., 1], column[..., 2]) - pit_depth
    return torch.where(torch.isfinite(heights), heights, pit)


def box_positions(
    columns: torch.Tensor,
    base_pos_w: torch.Tensor,
    window_columns: int,
    length: float,
    window_behind: float,
    half_width: float,
    box_half_height: float,
    parked_z: float,
    seam_overlap: float,
) -> torch.Tensor:
    """Centres (N, 2W, 3) of each env's box pool (left halves, then right halves) on the W columns of its
    course from `window_behind` metres behind the robot; boxes past the course's end are parked."""
    first = column_index(columns, (base_pos_w[:, 0] - window_behind).unsqueeze(1)).clamp(min=0)
    index = (first + torch.arange(window_columns, device=columns.device)).clamp(max=columns.shape[1] - 1)
    column = torch.gather(columns, 1, index.unsqueeze(-1).expand(-1, -1, 3))  # (N, W, 3)
    valid = torch.isfinite(column[..., 0])
    cx = torch.where(valid, column[..., 0] + length / 2, 0.0)
    centre_y = (half_width - seam_overlap) / 2  # each box reaches seam_overlap past the centre line
    left = torch.stack([cx, torch.full_like(cx, centre_y), column[..., 1] - box_half_height], dim=-1)
    right = torch.stack([cx, torch.full_like(cx, -centre_y), column[..., 2] - box_half_height], dim=-1)
    boxes = torch.cat([left, right], dim=1)
    boxes[..., 2] = torch.where(torch.cat([valid, valid], dim=1), boxes[..., 2], parked_z)
    return boxes


def scan_points_w(qpos: torch.Tensor, points_b: torch.Tensor) -> torch.Tensor:
    """World-frame xy (N, P, 2) of scan points (P, 2) given in each trunk's yaw frame (qpos: pos, quat wxyz)."""
    yaw = quat_to_euler(qpos[:, 3:7])[:, 2]
    return qpos[:, 0:2].unsqueeze(1) + yaw_rotate(yaw, points_b.expand(qpos.shape[0], -1, -1))
