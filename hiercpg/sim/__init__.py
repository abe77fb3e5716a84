"""The one place that touches MuJoCo Warp: model/data, graph capture, resets and torch views."""

from hiercpg.sim.device import resolve_device
from hiercpg.sim.simulation import Simulation, SimulationCfg
from hiercpg.sim.torch_graph import TorchGraph

__all__ = ["Simulation", "SimulationCfg", "TorchGraph", "resolve_device"]
