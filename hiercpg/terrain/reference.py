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


TOUCH = 1.0e-3
"""Columns whose boxes are at most this far apart in x [m] touch: no gap between them (kernels too)."""


def box_reach(columns: torch.Tensor, length: float, seam_overlap: float) -> torch.Tensor:
    """How far each column side's box reaches back and forward under its neighbours (N, C, 2 sides, 2) [m]:
    up to `seam_overlap` under a touching neighbour at least as high, whose box then holds the reach inside it
    (the union of the boxes stays the terrain), never into a gap or over lower ground. Two flush boxes of one
    height trap a foot on their shared face as the two halves of a column do (CurriculumTerrainCfg.seam_overlap)."""
    start, tops = columns[..., 0], columns[..., 1:]
    pad = torch.full_like(start[:, :1], torch.inf)
    previous, following = torch.cat([-pad, start[:, :-1]], 1), torch.cat([start[:, 1:], pad], 1)
    none = torch.full_like(tops[:, :1], -torch.inf)  # no neighbour: lower than anything
    previous_tops, following_tops = torch.cat([none, tops[:, :-1]], 1), torch.cat([tops[:, 1:], none], 1)
    back_touches = (previous + length >= start - TOUCH).unsqueeze(-1) & (previous_tops >= tops)
    forward_touches = (following <= start + length + TOUCH).unsqueeze(-1) & (following_tops >= tops)
    back = torch.where(back_touches, (start - previous).clamp(0.0, seam_overlap).unsqueeze(-1), 0.0)
    forward = torch.where(forward_touches, (following - start).clamp(0.0, seam_overlap).unsqueeze(-1), 0.0)
    return torch.stack([back, forward], dim=-1)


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
) -> tuple[torch.Tensor, torch.Tensor]:
    """Centres and half sizes (N, 2W, 3) of each env's box pool (left halves, then right halves) on the W
    columns of its course from `window_behind` metres behind the robot; boxes past the course's end are parked.
    Each box reaches seam_overlap past the centre line, and along x as box_reach says."""
    first = column_index(columns, (base_pos_w[:, 0] - window_behind).unsqueeze(1)).clamp(min=0)
    index = (first + torch.arange(window_columns, device=columns.device)).clamp(max=columns.shape[1] - 1)
    column = torch.gather(columns, 1, index.unsqueeze(-1).expand(-1, -1, 3))  # (N, W, 3)
    reach = torch.gather(box_reach(columns, length, seam_overlap), 1, index[..., None, None].expand(-1, -1, 2, 2))
    back, forward = reach[..., 0].transpose(1, 2).flatten(1), reach[..., 1].transpose(1, 2).flatten(1)  # (N, 2W)
    valid = torch.isfinite(column[..., 0]).repeat(1, 2)
    start = column[..., 0].repeat(1, 2)
    cx = torch.where(valid, start + (length + forward - back) / 2, 0.0)
    half_length = torch.where(valid, (length + back + forward) / 2, length / 2)
    centre_y = (half_width - seam_overlap) / 2  # each box reaches seam_overlap past the centre line
    side = torch.cat([torch.ones_like(column[..., 0]), -torch.ones_like(column[..., 0])], dim=1)
    z = torch.where(valid, torch.cat([column[..., 1], column[..., 2]], dim=1) - box_half_height, parked_z)
    centres = torch.stack([cx, centre_y * side, z], dim=-1)
    sizes = torch.stack(
        [half_length, torch.full_like(cx, (half_width + seam_overlap) / 2), torch.full_like(cx, box_half_height)], -1
    )
    return centres, sizes


def scan_points_w(qpos: torch.Tensor, points_b: torch.Tensor) -> torch.Tensor:
    """World-frame xy (N, P, 2) of scan points (P, 2) given in each trunk's yaw frame (qpos: pos, quat wxyz)."""
    yaw = quat_to_euler(qpos[:, 3:7])[:, 2]
    return qpos[:, 0:2].unsqueeze(1) + yaw_rotate(yaw, points_b.expand(qpos.shape[0], -1, -1))
