"""The one place that touches MuJoCo Warp: model/data, graph capture, resets and torch views."""

import warp as wp

wp.config.quiet = True  # before mujoco_warp initialises warp: no banner or per-module compile lines

from hiercpg.sim.device import resolve_device  # noqa: E402
from hiercpg.sim.simulation import Simulation, SimulationCfg  # noqa: E402

__all__ = ["Simulation", "SimulationCfg", "resolve_device"]
