"""Terrain generation and height queries."""

from hiercpg.terrain.flat import FlatTerrain, FlatTerrainCfg

__all__ = ["FlatTerrain", "FlatTerrainCfg"]
