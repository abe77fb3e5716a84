"""hiercpg: hierarchical CPG locomotion (spinal + descending policies) on MuJoCo Warp and rsl_rl."""

from pathlib import Path

import warp as wp

wp.config.log_level = wp.LOG_WARNING  # no init banner or per-module compile lines from warp

__version__ = "0.1.0"

ROOT_DIR = Path(__file__).resolve().parent.parent
RESOURCES_DIR = ROOT_DIR / "resources"
LOGS_DIR = ROOT_DIR / "logs"
A1_XML = RESOURCES_DIR / "a1" / "a1.xml"


def committed_policy(task: str) -> Path:
    """Where the repository keeps the trained policy of a task (resources/policies/<task>.pt)."""
    return RESOURCES_DIR / "policies" / f"{task}.pt"
