"""Warp kernels compiled before the first step needs them: warp's modules compile one after another at their
first launch unless loaded ahead, in parallel threads."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from unittest import mock

import numpy as np
import warp as wp

STEP_MODULES = (
    "mujoco_warp._src.forward",
    "mujoco_warp._src.smooth",
    "mujoco_warp._src.sensor",
    "mujoco_warp._src.passive",
    "mujoco_warp._src.derivative",
    "mujoco_warp._src.solver",
    "mujoco_warp._src.support",
    "mujoco_warp._src.constraint",
)
"""MuJoCo Warp's modules of import time that one step launches (its per-model kernels are built while a step
runs, each its own module: compile_ahead() finds those with a dry run of the step); the caller adds its own."""


def preload_kernels(device: str, module_names: tuple[str, ...] = STEP_MODULES, max_workers: int | None = None) -> int:
    """Compile (or load from warp's cache) these warp modules in parallel threads; returns how many.

    Left to themselves, warp's modules compile one after another at their first launch; the first env step
    then waits for each in turn. Names that are not imported (or not in this MuJoCo Warp) are skipped."""
    modules = [wp.get_module(name) for name in module_names if name in sys.modules]
    workers = max_workers if max_workers is not None else min(len(modules), os.cpu_count() or 1)
    wp.force_load(device=device, modules=modules, max_workers=workers)
    return len(modules)


def compile_ahead(launches: Callable[[], None], device: str, max_workers: int | None = None) -> list[str]:
    """Compile the warp modules that `launches` would launch, in parallel threads, running none of its kernels.

    MuJoCo Warp builds its per-model kernels (each its own module) while a step runs, so on an empty kernel
    cache they compile one after another at their first launch. A dry run, with warp's launches replaced by
    a recorder and both branches of its graph conditionals taken once, names them first. Returns the names
    of the modules loaded."""
    variants: dict[tuple[int, int | None], tuple[wp.Module, int | None]] = {}

    def record(kernel: wp.Kernel, dim: object, block_dim: int | None) -> None:
        if 0 in np.atleast_1d(dim):
            return  # warp launches nothing and loads no module (a model without tendons, flexes, ...)
        variants.setdefault((id(kernel.module), block_dim), (kernel.module, block_dim))

    def launch(kernel: wp.Kernel, dim: object, *args: object, block_dim: int | None = None, **kwargs: object) -> None:
        record(kernel, dim, args[10] if len(args) > 10 else block_dim)  # launch()'s 13th parameter

    def launch_tiled(*args: object, **kwargs: object) -> None:
        record(kwargs.get("kernel", args[0] if args else None), kwargs["dim"], kwargs["block_dim"])

    def capture_if(condition: wp.array, on_true=None, on_false=None, stream=None, **kwargs: object) -> None:
        for branch in (on_true, on_false):
            if callable(branch):
                branch(**kwargs)

    def capture_while(condition: wp.array, while_body, stream=None, **kwargs: object) -> None:
        if callable(while_body):
            while_body(**kwargs)

    with mock.patch.multiple(
        wp, launch=launch, launch_tiled=launch_tiled, capture_if=capture_if, capture_while=capture_while
    ):
        launches()
    workers = max_workers if max_workers is not None else min(len(variants), os.cpu_count() or 1)

    def load(variant: tuple[wp.Module, int | None]) -> None:
        wp.force_load(device=device, modules=[variant[0]], block_dim=variant[1], max_workers=1)

    with ThreadPoolExecutor(max_workers=max(workers, 1)) as pool:
        list(pool.map(load, variants.values()))
    return sorted({module.name for module, _ in variants.values()})
