"""Course generation: each terrain tile is a row of box columns along +x, described by plain arrays.

A course is C columns, each `column_length` long in x, with two lateral halves (y >= 0 and y < 0)
whose tops may differ (random uneven ground). Column starts need not be contiguous: the space
between two columns is a gap. Everything here is numpy and deterministic given a seed, so tests
can check heights, gap widths and step sizes directly.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

TERRAIN_TYPES = ("stairs_up", "stairs_down", "platforms", "gaps", "uneven")


@dataclass(frozen=True)
class CourseCfg:
    """Geometry of the courses and how each type's difficulty scales from level 0 to the top level.

    A difficulty tuple holds a type's size at evenly spaced difficulties from 0 to 1, linear in between:
    two values are a linear ramp, one value per level gives each level its own size.
    """

    column_length: float = 0.31
    """x extent of one box column = the stair step width [m]."""
    course_length: float = 45.0
    """Total course length [m]: more than 20 s at 2 m/s, so no robot runs out of terrain."""
    start_length: float = 1.24
    """Flat start zone before the first feature [m] (a multiple of column_length)."""
    num_steps: int = 5
    """Steps per flight; a stairs course is flight after flight, each followed by a landing."""
    landing_columns: int = 4
    """Flat columns between two flights (4 x 0.31 = 1.24 m, the paper course's landing): over half of
    a stairs course is steps, where one flight and a plateau gave the steps ~3 % of the samples."""
    step_height: tuple[float, ...] = (0.05, 0.18)
    """Stair riser height [m]."""
    platform_height: tuple[float, ...] = (0.05, 0.50)
    """Height of the high obstacles [m]."""
    platform_columns: int = 3
    """Obstacle length in columns (3 x 0.31 = 0.93 m)."""
    platform_spacing_columns: int = 8
    """Flat columns between two obstacles."""
    gap_width: tuple[float, ...] = (0.05, 0.50)
    """Gap width [m]."""
    gap_spacing_columns: int = 4
    """Columns of ground between two gaps (4 x 0.31 = 1.24 m)."""
    uneven_amplitude: tuple[float, ...] = (0.02, 0.10)
    """Random heights of the uneven ground are uniform in +-amplitude [m]."""


def _lerp(sizes: tuple[float, ...], difficulty: float) -> float:
    """The size at a difficulty in [0, 1] of sizes given at evenly spaced difficulties (CourseCfg)."""
    if len(sizes) < 2:
        raise ValueError(f"a difficulty range needs at least two sizes (got {sizes})")
    return float(np.interp(difficulty, np.linspace(0.0, 1.0, len(sizes)), sizes))


CourseColumns = tuple[np.ndarray, list[tuple[str, float, float]]]
"""A course's columns (C, 3: x start, left top, right top) and its segments' (type, x start, x end)."""


def make_course(kind: str, difficulty: float, cfg: CourseCfg, rng: np.random.Generator) -> np.ndarray:
    """Columns (C, 3) of one course: x start, top of the y >= 0 half, top of the y < 0 half [m]."""
    if kind not in TERRAIN_TYPES:
        raise ValueError(f"unknown terrain type '{kind}' (known: {', '.join(TERRAIN_TYPES)})")
    length = cfg.column_length
    starts: list[float] = []
    tops: list[tuple[float, float]] = []

    def flat_until(x: float, end: float, height: float) -> float:
        while x < end - 1e-9:
            starts.append(x)
            tops.append((height, height))
            x += length
        return x

    x = 0.0
    if kind in ("stairs_up", "stairs_down"):
        rise = _lerp(cfg.step_height, difficulty) * (1.0 if kind == "stairs_up" else -1.0)
        height = 0.0
        x = flat_until(x, cfg.start_length, height)
        while x < cfg.course_length:
            for _ in range(cfg.num_steps):
                height += rise
                x = flat_until(x, x + length, height)
            x = flat_until(x, x + cfg.landing_columns * length, height)
    elif kind == "platforms":
        obstacle = _lerp(cfg.platform_height, difficulty)
        x = flat_until(x, cfg.start_length, 0.0)
        while x < cfg.course_length:
            x = flat_until(x, x + cfg.platform_columns * length, obstacle)
            x = flat_until(x, x + cfg.platform_spacing_columns * length, 0.0)
    elif kind == "gaps":
        gap = _lerp(cfg.gap_width, difficulty)
        x = flat_until(x, cfg.start_length, 0.0)
        while x < cfg.course_length:
            x += gap
            x = flat_until(x, x + cfg.gap_spacing_columns * length, 0.0)
    else:  # uneven
        amplitude = _lerp(cfg.uneven_amplitude, difficulty)
        x = flat_until(x, cfg.start_length, 0.0)
        while x < cfg.course_length:
            starts.append(x)
            tops.append(tuple(rng.uniform(-amplitude, amplitude, 2)))
            x += length
    return np.column_stack([np.array(starts), np.array(tops)])


def make_course_bank(cfg: CourseCfg, num_levels: int, variants: int, seed: int) -> np.ndarray:
    """All courses, (types, levels, variants, C, 3), padded with columns at +inf (no terrain)."""
    rng = np.random.default_rng(seed)
    courses = [
        [
            [make_course(kind, level / max(num_levels - 1, 1), cfg, rng) for _ in range(variants)]
            for level in range(num_levels)
        ]
        for kind in TERRAIN_TYPES
    ]
    width = max(c.shape[0] for per_type in courses for per_level in per_type for c in per_level)
    bank = np.full((len(TERRAIN_TYPES), num_levels, variants, width, 3), np.inf, dtype=np.float32)
    for t, per_type in enumerate(courses):
        for level, per_level in enumerate(per_type):
            for v, course in enumerate(per_level):
                bank[t, level, v, : course.shape[0]] = course
    return bank


SEGMENT_FIELDS = {
    "flat": ("length",),
    "stairs_up": ("step_height", "step_width", "steps"),
    "stairs_down": ("step_height", "step_width", "steps"),
    "box": ("height", "length"),
    "gap": ("width",),
    "uneven": ("amplitude", "length"),
}
"""A user course is a JSON list of segments in walking order, each {"type": ..., **these fields}."""


def _is_number(value: object) -> bool:
    """A JSON number (true and false are not)."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def course_from_segments(
    segments: list[dict], column_length: float, rng: np.random.Generator
) -> tuple[np.ndarray, list[tuple[str, float, float]]]:
    """Columns (C, 3) of a course given as segments, and each segment's (type, x_start, x_end) [m].

    Lengths are rounded up to whole columns; stair treads and gaps may be any width (treads from half a
    column up).
    """
    starts: list[float] = []
    tops: list[tuple[float, float]] = []
    spans: list[tuple[str, float, float]] = []
    x, height = 0.0, 0.0

    def columns(count: int, top: float) -> None:
        nonlocal x
        for _ in range(count):
            starts.append(x)
            tops.append((top, top))
            x += column_length

    def tread(width: float, top: float, end_anchored: bool) -> None:
        """One stair tread of any width, from boxes one column long: the boxes of a wide tread overlap, and
        the box of a narrow one reaches under the higher neighbouring tread (the next one going up, the
        previous one going down), where the union of the boxes is still the staircase (heights() takes the
        top of the overlapping boxes). Next to a gap a narrow tread would reach into it: keep stairs
        between ground segments."""
        nonlocal x
        end = x + width
        if width < column_length:
            box_starts = [end - column_length if end_anchored else x]
        else:
            count = math.ceil(width / column_length - 1e-9)
            box_starts = [min(x + k * column_length, end - column_length) for k in range(count)]
        for box_start in box_starts:
            starts.append(box_start)
            tops.append((top, top))
        x = end

    for index, segment in enumerate(segments):
        kind = segment.get("type") if isinstance(segment, dict) else None
        if kind not in SEGMENT_FIELDS:
            raise ValueError(f"course segment {index}: type must be one of {', '.join(SEGMENT_FIELDS)} (got {kind!r})")
        unknown = sorted(set(segment) - {"type", *SEGMENT_FIELDS[kind]})
        if unknown:
            raise ValueError(
                f"course segment {index} ({kind}): unknown key(s) {', '.join(map(repr, unknown))}; "
                f"a {kind} segment takes {', '.join(SEGMENT_FIELDS[kind])}"
            )
        missing = [f for f in SEGMENT_FIELDS[kind] if not _is_number(segment.get(f))]
        if missing:
            raise ValueError(f"course segment {index} ({kind}) needs numeric {', '.join(missing)}")
        if "steps" in segment and segment["steps"] != int(segment["steps"]):
            raise ValueError(f"course segment {index} ({kind}): steps must be a whole number (got {segment['steps']})")
        if any(segment[f] < 0 for f in SEGMENT_FIELDS[kind]):
            raise ValueError(f"course segment {index} ({kind}) has a negative size")
        start = x
        if kind == "flat":
            columns(math.ceil(segment["length"] / column_length - 1e-9), height)
        elif kind in ("stairs_up", "stairs_down"):
            width = segment["step_width"]
            if width < column_length / 2:
                raise ValueError(f"course segment {index}: step_width must be at least {column_length / 2:g} m")
            sign = 1.0 if kind == "stairs_up" else -1.0
            for _ in range(int(segment["steps"])):
                height += sign * segment["step_height"]
                tread(width, height, end_anchored=sign < 0)
        elif kind == "box":
            columns(math.ceil(segment["length"] / column_length - 1e-9), height + segment["height"])
        elif kind == "gap":
            x += segment["width"]
        else:
            for _ in range(math.ceil(segment["length"] / column_length - 1e-9)):
                starts.append(x)
                tops.append(tuple(height + rng.uniform(-segment["amplitude"], segment["amplitude"], 2)))
                x += column_length
        spans.append((kind, start, x))
    if not starts:
        raise ValueError("a course needs at least one segment with ground")
    return np.column_stack([np.array(starts), np.array(tops)]), spans


def load_course(path: Path, column_length: float = CourseCfg.column_length, seed: int = 0) -> CourseColumns:
    """Columns and segment spans of a course file (a JSON list of segments, SEGMENT_FIELDS); a ValueError with
    one line for a missing or bad file."""
    if not path.is_file():
        raise ValueError(f"course file '{path}' does not exist")
    try:
        segments = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise ValueError(f"course file '{path}' is not valid JSON: {error}") from None
    if not isinstance(segments, list) or not segments:
        raise ValueError(f"course file '{path}' must hold a non-empty JSON list of segments")
    return course_from_segments(segments, column_length, np.random.default_rng(seed))
