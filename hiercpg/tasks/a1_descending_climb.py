"""Phase 2, the climbing recipe (issue "Phase 2 that climbs"): a1_descending with the changes that the
evidence in docs/results.md supports, kept as its own task so that a1_descending and its committed policy
still reproduce (this recipe's policy is resources/policies/a1_descending_climb.pt).

What differs from a1_descending, and why:
- offsets x_off in +-0.12 m and z_off in -0.08 .. +0.20 m, action 0 = no offset, action scale 0.5: with
  +-0.1 m the swing foot peaks 0.17 m above the stance plane, short of an 18 cm riser plus the foot, and
  the leg reaches only ~0.06 m below the nominal stance, so a deeper negative range is clipped by the IK;
- the height scan from 0.3 m behind to 0.5 m ahead of the trunk centre: the hind feet (hips at -0.18 m)
  see the step they stand on (an MLP has no memory of what the front feet saw);
- the action penalty at 0.5 dt on the unit action: at 0.001 dt it is ~0.01 % of the reward, the first
  policy kept ~3 cm offsets on flat ground and robots fell when it was switched off;
- init std 0.5 (x scale 0.5: a quarter of each range, as phase 1), below the std cap, which the runner
  now keeps the parameter inside so the noise can shrink.
"""

from __future__ import annotations

import dataclasses

from hiercpg.envs import rewards as rew
from hiercpg.envs.config import HeightScanCfg, RewardCfg
from hiercpg.envs.descending_env import DescendingEnv, DescendingEnvCfg, OffsetCfg
from hiercpg.rl.config import PolicyCfg, TrainCfg
from hiercpg.tasks import a1_descending
from hiercpg.tasks.a1_descending import DESCENDING_REWARDS

ENV_CLASS = DescendingEnv

CLIMB_OFFSETS = OffsetCfg(x_range=(-0.12, 0.12), z_range=(-0.08, 0.20), action_scale=0.5)
CLIMB_SCAN = HeightScanCfg(x=tuple(round(0.05 * i - 0.3, 2) for i in range(17)))
CLIMB_REWARDS = tuple(
    rew.RewardTerm(t.name, t.function, 0.5) if t.name == "descending_action" else t for t in DESCENDING_REWARDS
)


def env_cfg() -> DescendingEnvCfg:
    """a1_descending with wider, zero-centred offsets, a scan over the hind feet and a real action penalty;
    16384 envs on a GPU (the curriculum env ran 654-710 k policy steps/s there on an H100, 4x 4096's PPO rate)."""
    return dataclasses.replace(
        a1_descending.env_cfg(),
        num_envs=16384,
        offsets=CLIMB_OFFSETS,
        height_scan=CLIMB_SCAN,
        rewards=RewardCfg(terms=CLIMB_REWARDS),
    )


def train_cfg() -> TrainCfg:
    """Phase 2's PPO, init std 0.5."""
    return TrainCfg(
        experiment_name="a1_descending_climb",
        max_iterations=1500,
        policy=PolicyCfg(init_std=0.5),
        cpu_max_iterations=10,
        cpu_num_envs=40,
    )
