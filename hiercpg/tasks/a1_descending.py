"""Phase 2 (Sections III-B, III-C): the descending policy (x_off, z_off of 4 legs) over the frozen spinal
policy, on curriculum terrain of stairs up and down, platforms, gaps and uneven ground.

Table I's phase-2 rewards; what the paper leaves open is chosen as follows, each for the reason given (the
previous recipe, a1_descending_climb, is this one with z_off to +0.20 m and without the last three items):
- offsets x_off in +-0.12 m and z_off in -0.08 .. +0.25 m, action 0 = no offset, action scale 0.5: with
  +0.10 m the swing foot peaks 0.17 m above the stance plane, short of an 18 cm riser plus the foot, with +0.20 m
  0.27 m, short of the 0.30 m box plus the foot; +0.25 m lifts it 0.32 m with the foot ahead of the hip, and
  more gains nothing (the folded leg's reach: tests/test_ik.py);
- the action penalty at 0.5 dt on the unit action (at the paper's 0.001 dt the offsets stay on flat ground);
- the height map from 0.3 m behind the trunk centre (the hind feet see the step they stand on) to 0.8 m
  ahead (the paper's reach: 0.4 s of preview at 2 m/s, where 0.5 m gave 0.25 s);
- the heading error in the observation: without it neither policy can hold the course's direction, and a
  trial at 0.5 m/s walks ~43 s on a 4 m wide walkway;
- platform levels 0.04 m apart from 0.25 to 0.45 m, 1.24 m long (the paper course's box), on twice the envs
  of any other type, where the previous recipe's levels stalled at 0.30-0.35 m; stairs to 0.22 m risers;
  commands drawn towards both ends of 0.5 .. 2.0 m/s, where most course trials failed.
"""

from __future__ import annotations

import dataclasses

from hiercpg.envs import observations as obs
from hiercpg.envs import rewards as rew
from hiercpg.envs.config import CommandCfg, HeightScanCfg, ObservationCfg, RewardCfg
from hiercpg.envs.descending_env import DescendingEnv, DescendingEnvCfg, OffsetCfg
from hiercpg.rl.config import PolicyCfg, TrainCfg, TrainStage
from hiercpg.tasks.a1_spinal import SPINAL_REWARDS, SPINAL_TERMS
from hiercpg.terrain import CourseCfg, CurriculumTerrainCfg

ENV_CLASS = DescendingEnv

DESCENDING_REWARDS: tuple[rew.RewardTerm, ...] = (
    *(rew.RewardTerm(t.name, t.function, 0.01) if t.name == "feet_contact_forces" else t for t in SPINAL_REWARDS),
    rew.RewardTerm("feet_stumble", rew.feet_stumble, 1.0),
    rew.RewardTerm("descending_action", rew.descending_action, 0.5),
    rew.RewardTerm("feet_vertical_surface", rew.feet_vertical_surface, 1.0),
)
"""Table I, phase 2: phase 1's terms with the contact-force weight at 0.01 dt, plus stumble, action and
vertical-surface penalties (the paper gives no weight for the last; 1 dt per foot here)."""

DESCENDING_TERMS: tuple[obs.ObsTerm, ...] = (
    *SPINAL_TERMS,
    obs.ObsTerm("heading_error", obs.heading_error, noise=0.05, group="imu"),
    obs.ObsTerm("height_map", obs.base_height_over_map, scale=5.0, noise=0.1, group="vision"),
)

OFFSETS = OffsetCfg(x_range=(-0.12, 0.12), z_range=(-0.08, 0.25), action_scale=0.5)
SCAN = HeightScanCfg(x=tuple(round(0.05 * i - 0.3, 2) for i in range(23)))
COURSES = CourseCfg(
    step_height=(0.05, 0.08, 0.11, 0.13, 0.15, 0.165, 0.18, 0.19, 0.20, 0.22),
    platform_height=(0.05, 0.12, 0.19, 0.25, 0.29, 0.33, 0.37, 0.41, 0.45, 0.50),
    platform_columns=4,
)
TERRAIN = CurriculumTerrainCfg(courses=COURSES, type_shares=(1, 1, 2, 1, 1))


def env_cfg() -> DescendingEnvCfg:
    """16384 envs on a GPU; commands vx in [0.5, 2.0] m/s, favouring both ends."""
    return DescendingEnvCfg(
        num_envs=16384,
        commands=CommandCfg(favour_range_ends=True),
        observations=ObservationCfg(terms=DESCENDING_TERMS),
        rewards=RewardCfg(terms=DESCENDING_REWARDS),
        terrain=TERRAIN,
        height_scan=SCAN,
        offsets=OFFSETS,
        spinal_terms=SPINAL_TERMS,
    )


def train_cfg() -> TrainCfg:
    """The same PPO and [512, 256, 128] networks as phase 1, init std 0.5 (x scale 0.5: a quarter of each range).

    1800 iterations in two stages of one run (`python train.py --task a1_descending --headless`); from iteration
    700 on, a sharper tracking reward (sigma 0.25 -> 0.1) and a tenth of the entropy bonus (0.01 -> 0.001).
    Trained on at sigma 0.25 the policy stands before hard terrain at slow commands (standing at 0.5 m/s still
    earns exp(-1) = 37 % of the tracking reward; at sigma 0.1, 8 %). With the entropy bonus at 0.01 the second
    stage's action std keeps growing and its slow speeds collapse after ~1300 iterations (the paper's course at
    seed 4, 0.5 m/s: 43 of 50 at 1200, 1 at 1396); at 0.001 they hold to 2065 at least. The second stage runs
    to 1800 because the platforms master only there (at 1199 their mean level is 6.24 with 32 % on the top
    three rows, at 1800 6.85 and 69 %; docs/results.md). The committed policy is this recipe's seed-2 lineage at 1800.
    """
    return TrainCfg(
        experiment_name="a1_descending",
        max_iterations=1800,
        policy=PolicyCfg(init_std=0.5),
        stages=(TrainStage(700, ("rewards.params.tracking_sigma=0.1", "train.algorithm.entropy_coef=0.001")),),
        cpu_max_iterations=10,
        cpu_num_envs=40,
    )


def previous_recipe() -> DescendingEnvCfg:
    """a1_descending_climb's env (the recipe before this one): z_off to +0.20 m, no heading, the scan to 0.5 m
    ahead, linear levels, equal type shares, uniform commands; the fall rule is today's."""
    return dataclasses.replace(
        env_cfg(),
        offsets=dataclasses.replace(OFFSETS, z_range=(-0.08, 0.20)),
        commands=CommandCfg(),
        observations=ObservationCfg(terms=(*SPINAL_TERMS, DESCENDING_TERMS[-1])),
        terrain=CurriculumTerrainCfg(),
        height_scan=HeightScanCfg(x=tuple(round(0.05 * i - 0.3, 2) for i in range(17))),
    )
