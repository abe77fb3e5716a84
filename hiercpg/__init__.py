"""hiercpg: hierarchical CPG locomotion (spinal + descending policies) on MuJoCo Warp and rsl_rl."""

from pathlib import Path

import warp as wp

wp.config.log_level = wp.LOG_WARNING  # no init banner or per-module compile lines from warp


def _init_warp() -> None:
    """warp's native init prints a CUDA-driver warning on every machine without a driver (CPU-only CI, a
    laptop); there, initialise with stderr muted. With a driver, as usual (its errors matter)."""
    import ctypes.util
    import os
    import sys

    if ctypes.util.find_library("cuda") is not None:
        return
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
            wp.init()
    finally:
        os.dup2(saved, 2)
        os.close(saved)


_init_warp()

__version__ = "0.1.0"

ROOT_DIR = Path(__file__).resolve().parent.parent
RESOURCES_DIR = ROOT_DIR / "resources"
LOGS_DIR = ROOT_DIR / "logs"
A1_XML = RESOURCES_DIR / "a1" / "a1.xml"


def committed_policy(task: str) -> Path:
    """Where the repository keeps the trained policy of a task (resources/policies/<task>.pt)."""
    return RESOURCES_DIR / "policies" / f"{task}.pt"
