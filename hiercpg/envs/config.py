"""Environment configuration: frozen dataclasses, one section per concern.

A task is a function returning an EnvCfg; derive variants with dataclasses.replace. Nothing mutates
a config after construction (the env keeps derived values, such as dt, as its own attributes).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

from hiercpg.cpg import CpgCfg
from hiercpg.delays import DelayCfg
from hiercpg.envs import observations as obs
from hiercpg.envs import rewards as rew
from hiercpg.envs.randomization import RandomizationCfg
from hiercpg.envs.state import RobotState
from hiercpg.sim import SimulationCfg
from hiercpg.sim.actuation import PdGains
from hiercpg.terrain import FlatTerrainCfg, TerrainCfg


@dataclass(frozen=True)
class CommandCfg:
    """Velocity commands in the body frame, resampled at reset and every resampling_time_s."""

    vx_range: tuple[float, float] = (0.5, 2.0)
    vy_range: tuple[float, float] = (0.0, 0.0)
    yaw_rate_range: tuple[float, float] = (0.0, 0.0)
    resampling_time_s: float = 10.0


@dataclass(frozen=True)
class InitStateCfg:
    """Randomised start: uniform noise of the given half-widths around the nominal stance."""

    base_height: float = 0.32
    """Trunk height above the terrain at reset [m] (nominal stance: body_height + foot radius)."""
    xy_range: float = 0.5
    yaw_range: float = 0.0
    roll_pitch_range: float = 0.05
    joint_pos_range: float = 0.1
    base_lin_vel_range: float = 0.2
    base_ang_vel_range: float = 0.2


@dataclass(frozen=True)
class TerminationCfg:
    """Falls end an episode: trunk contact, tilt beyond max_tilt, or the trunk too low."""

    trunk_contact: bool = True
    max_tilt: float = 1.0
    """|roll| or |pitch| above this [rad] is a fall."""
    min_base_height: float = 0.15
    """Trunk height above the terrain below it [m]."""

    def fallen(self, state: RobotState, ground_height: torch.Tensor) -> torch.Tensor:
        """(N,) bool: the fall rule, for the env and for sim2sim alike (ground_height (N,) under the trunk)."""
        tilted = (state.base_euler[:, :2].abs() > self.max_tilt).any(dim=1)
        low = state.base_pos_w[:, 2] - ground_height < self.min_base_height
        fallen = tilted | low
        return fallen | state.trunk_contact if self.trunk_contact else fallen


@dataclass(frozen=True)
class HeightScanCfg:
    """Terrain heights on a yaw-aligned grid (17 x 11 points, 0.05 m apart), by default in front of the trunk."""

    x: tuple[float, ...] = tuple(round(0.05 * i, 2) for i in range(17))
    """Forward offsets from the trunk centre [m] (the paper: "in front of the robot")."""
    y: tuple[float, ...] = tuple(round(0.05 * (i - 5), 2) for i in range(11))
    """Lateral offsets [m]."""


@dataclass(frozen=True)
class ObservationCfg:
    """Policy observation terms; the critic sees the same terms without noise."""

    terms: tuple[obs.ObsTerm, ...] = ()
    """The task's terms, in order (hiercpg/tasks); the env refuses an empty list."""
    add_noise: bool = True
    clip: float = 100.0


@dataclass(frozen=True)
class RewardCfg:
    """Explicit reward terms (name, function, weight in units of dt) and their shared constants."""

    terms: tuple[rew.RewardTerm, ...] = ()
    """The task's terms (hiercpg/tasks)."""
    params: rew.RewardParams = field(default_factory=rew.RewardParams)
    contact_force_threshold: float = 1.0
    """A foot is in contact when its net contact force exceeds this [N]."""
    only_positive_rewards: bool = True
    """Clip each step's total reward at zero (legged_gym's default): without it the unbounded yaw and
    orientation penalties make an early fall the better return, and training learns to fall."""


@dataclass(frozen=True)
class EnvCfg:
    """Everything a LeggedEnv needs; tasks return instances of this (or of a subclass)."""

    num_envs: int = 4096
    episode_length_s: float = 20.0
    physics_dt: float = 0.001
    """1 kHz PD and CPG integration."""
    decimation: int = 10
    """Physics substeps per policy step: 100 Hz policy."""
    action_scale: float = 0.25
    """Policy outputs are multiplied by this, then clipped to [-1, 1] and mapped onto the CPG ranges
    (DeepTransition's convention: a unit-std Gaussian explores a quarter of each range)."""
    robot_xml: str = "a1/a1.xml"
    """Robot MJCF, relative to resources/."""
    sim: SimulationCfg = field(default_factory=SimulationCfg)
    cpg: CpgCfg = field(default_factory=CpgCfg)
    pd: PdGains = field(default_factory=PdGains)
    commands: CommandCfg = field(default_factory=CommandCfg)
    init_state: InitStateCfg = field(default_factory=InitStateCfg)
    terminations: TerminationCfg = field(default_factory=TerminationCfg)
    observations: ObservationCfg = field(default_factory=ObservationCfg)
    rewards: RewardCfg = field(default_factory=RewardCfg)
    terrain: TerrainCfg = field(default_factory=FlatTerrainCfg)
    height_scan: HeightScanCfg | None = None
    """None: no height map (phase 1)."""
    delay: DelayCfg = field(default_factory=DelayCfg)
    """Sensorimotor delay of the policies' inputs (the delay experiments; none while training)."""
    randomization: RandomizationCfg = field(default_factory=RandomizationCfg)
    """Domain randomisation (none by default; the robust tasks set hiercpg.envs.randomization.ROBUST)."""
