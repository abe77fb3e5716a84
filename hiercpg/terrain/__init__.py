"""Terrain generation and exact height queries (flat ground, and the box curriculum of phase 2)."""

from hiercpg.terrain.courses import TERRAIN_TYPES, CourseCfg, load_course, make_course, make_course_bank
from hiercpg.terrain.curriculum import CurriculumTerrain, CurriculumTerrainCfg
from hiercpg.terrain.flat import FlatTerrain, FlatTerrainCfg

Terrain = FlatTerrain | CurriculumTerrain
TerrainCfg = FlatTerrainCfg | CurriculumTerrainCfg

__all__ = [
    "TERRAIN_TYPES",
    "CourseCfg",
    "CurriculumTerrain",
    "CurriculumTerrainCfg",
    "FlatTerrain",
    "FlatTerrainCfg",
    "Terrain",
    "TerrainCfg",
    "load_course",
    "make_course",
    "make_course_bank",
]
