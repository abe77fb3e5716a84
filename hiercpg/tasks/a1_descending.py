"""Phase 2 (Sections III-B, III-C): descending modulation over the frozen spinal policy, on curriculum terrain."""

from __future__ import annotations

from hiercpg.envs import observations as obs
from hiercpg.envs import rewards as rew
from hiercpg.envs.config import ObservationCfg, RewardCfg
from hiercpg.envs.descending_env import DescendingEnv, DescendingEnvCfg
from hiercpg.rl.config import TrainCfg
from hiercpg.tasks.a1_spinal import SPINAL_REWARDS, SPINAL_TERMS

ENV_CLASS = DescendingEnv

DESCENDING_REWARDS: tuple[rew.RewardTerm, ...] = (
    *(rew.RewardTerm(t.name, t.function, 0.01) if t.name == "feet_contact_forces" else t for t in SPINAL_REWARDS),
    rew.RewardTerm("feet_stumble", rew.feet_stumble, 1.0),
    rew.RewardTerm("descending_action", rew.descending_action, 0.001),
    rew.RewardTerm("feet_vertical_surface", rew.feet_vertical_surface, 1.0),
)
"""Table I, phase 2: phase 1's terms with the contact-force weight at 0.01 dt, plus stumble, action and
vertical-surface penalties (the paper gives no weight for the last; 1 dt per foot here)."""

DESCENDING_TERMS: tuple[obs.ObsTerm, ...] = (
    *SPINAL_TERMS,
    obs.ObsTerm("height_map", obs.base_height_over_map, scale=5.0, noise=0.1, group="vision"),
)


def env_cfg() -> DescendingEnvCfg:
    """Stairs up/down, platforms, gaps and uneven ground in 10 levels; commands vx in [0.5, 2.0] m/s; the
    spinal observation plus the height map; offsets in +-0.1 m (OffsetCfg's defaults)."""
    return DescendingEnvCfg(
        observations=ObservationCfg(terms=DESCENDING_TERMS),
        rewards=RewardCfg(terms=DESCENDING_REWARDS),
        spinal_terms=SPINAL_TERMS,
    )


def train_cfg() -> TrainCfg:
    """The same PPO and [512, 256, 128] networks as phase 1."""
    return TrainCfg(experiment_name="a1_descending", max_iterations=1500, cpu_max_iterations=10, cpu_num_envs=40)
