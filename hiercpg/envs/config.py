"""Environment configuration: frozen dataclasses, one section per concern.

A task is a function returning an EnvCfg; derive variants with dataclasses.replace. Nothing mutates
a config after construction (the env keeps derived values, such as dt, as its own attributes).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

from hiercpg.cpg import CpgCfg
from hiercpg.cpg.actuation import PdGains
from hiercpg.envs import observations as obs
from hiercpg.envs import rewards as rew
from hiercpg.envs.delays import DelayCfg
from hiercpg.envs.randomization import RandomizationCfg
from hiercpg.envs.state import RobotState
from hiercpg.sim import SimulationCfg
from hiercpg.terrain import FlatTerrainCfg, TerrainCfg


@dataclass(frozen=True)
class CommandCfg:
    """Velocity commands in the body frame, resampled at reset and every resampling_time_s."""

    vx_range: tuple[float, float] = (0.5, 2.0)
    vy_range: tuple[float, float] = (0.0, 0.0)
    yaw_rate_range: tuple[float, float] = (0.0, 0.0)
    resampling_time_s: float = 10.0
    favour_range_ends: bool = False
    """Draw each command from the arcsine distribution over its range (density highest at both ends; the outer
    tenth at each end gets 20 % of the draws, not 10 %) instead of uniformly."""
    vx_draw_exponent: float = 1.0
    """vx = low + u ** this * span for the draw u in [0, 1]: above 1 draws slow commands more often (2: 58 % of
    the draws in the range's lowest third, against 33 %)."""

    def __post_init__(self) -> None:
        if not self.vx_draw_exponent > 0:
            raise ValueError(f"commands.vx_draw_exponent must be above 0 (got {self.vx_draw_exponent})")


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


FALL_CAUSES = ("trunk_contact", "tilted", "low")
"""What can end an episode as a fall, in the order of TerminationCfg.fall_causes' columns."""


@dataclass(frozen=True)
class TerminationCfg:
    """A fall: the trunk touches the terrain, tilts beyond max_tilt, or sinks low over the ground its feet
    stand on. The same rule in training, the experiments and sim2sim."""

    max_tilt: float = 1.0
    """|roll| or |pitch| above this [rad] is a fall."""
    min_base_height: float = 0.12
    """Trunk centre above the support height, the mean terrain height under the four feet [m]. Against the
    feet, not one point under the trunk: at a 0.30 m box edge the ground under the trunk centre is the box
    top while the hind feet still stand 0.30 m below it, a normal climb."""
    ends_episode: tuple[str, ...] = FALL_CAUSES
    """The causes (of FALL_CAUSES) that end an episode; the others are still reported (fall_causes)."""

    def __post_init__(self) -> None:
        unknown = sorted(set(self.ends_episode) - set(FALL_CAUSES))
        if unknown:
            raise ValueError(f"unknown fall cause(s) {', '.join(unknown)} (known: {', '.join(FALL_CAUSES)})")

    def fall_causes(self, state: RobotState, support_height: torch.Tensor) -> torch.Tensor:
        """(N, 3) bool, columns as FALL_CAUSES, whether or not they end an episode; support_height (N,)."""
        tilted = (state.base_euler[:, :2].abs() > self.max_tilt).any(dim=1)
        low = state.base_pos_w[:, 2] - support_height < self.min_base_height
        return torch.stack([state.trunk_contact, tilted, low], dim=1)

    def fallen(self, state: RobotState, support_height: torch.Tensor) -> torch.Tensor:
        """(N,) bool: a cause that ends the episode."""
        return self.ends(self.fall_causes(state, support_height))

    def ends(self, causes: torch.Tensor) -> torch.Tensor:
        """(N,) bool: which rows of fall_causes (N, 3) end the episode."""
        ended = torch.zeros_like(causes[:, 0])
        for column, cause in enumerate(FALL_CAUSES):  # column views, no index tensor: safe in a graph capture
            if cause in self.ends_episode:
                ended = ended | causes[:, column]
        return ended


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
