"""Phase 2: a descending modulation policy over a frozen spinal policy (Sections III-B, III-C).

Each policy step runs the frozen spinal actor on the spinal observation (mu, nu for the CPG) and
takes the learned action as the foot offsets x_off, z_off of eq. 3-4. The policy observation is the
spinal observation followed by the height map, so the spinal observation is its first columns.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import torch
from tensordict import TensorDict

from hiercpg import committed_policy
from hiercpg.envs import observations as obs
from hiercpg.envs.config import EnvCfg, HeightScanCfg, InitStateCfg
from hiercpg.envs.legged_env import LeggedEnv
from hiercpg.policies import ActionMap, PolicyHead, offset_blocks, policy_contract
from hiercpg.sim import SimulationCfg
from hiercpg.terrain import CurriculumTerrainCfg, TerrainCfg


@dataclass(frozen=True)
class OffsetCfg:
    """The descending action: foot offsets x_off, z_off of eq. 3-4 (the paper gives no ranges)."""

    x_range: tuple[float, float] = (-0.1, 0.1)
    """x_off [m]: foothold placement fore and aft."""
    z_range: tuple[float, float] = (-0.1, 0.1)
    """z_off [m]: positive draws the foot towards the body."""
    action_scale: float = 0.25
    """Network output x this, clipped to [-1, 1] (phase 1's convention)."""


@dataclass(frozen=True)
class DescendingEnvCfg(EnvCfg):
    """Curriculum terrain, height map, offsets and the frozen spinal policy (its checkpoint and observation
    terms); the tasks give the observation and reward terms."""

    terrain: TerrainCfg = field(default_factory=CurriculumTerrainCfg)
    height_scan: HeightScanCfg | None = field(default_factory=HeightScanCfg)
    init_state: InitStateCfg = field(default_factory=lambda: InitStateCfg(xy_range=0.3))
    sim: SimulationCfg = field(default_factory=lambda: SimulationCfg(nconmax=64, njmax=192, native_ccd=False))
    """Box terrain: up to ~50 broadphase pairs per world next to risers (nconmax=24 overflowed on the
    courses); 15 contacts and 60 constraint rows per world measured at most (fallen robots included). The
    trunk meets the boxes by MuJoCo's primitive box-box test, so no GJK/EPA kernel runs."""
    offsets: OffsetCfg = field(default_factory=OffsetCfg)
    spinal_checkpoint: str = str(committed_policy("a1_spinal"))
    """The phase-1 actor (an exported actor file or a training checkpoint of a1_spinal)."""
    spinal_terms: tuple[obs.ObsTerm, ...] = ()
    """What the spinal actor reads: the first columns of the policy observation (the spinal task's terms)."""


SpinalActorLoader = Callable[[TensorDict, int, dict], torch.nn.Module]
"""Builds the frozen spinal actor from the env's observation groups (it reads 'spinal'), the spinal action width
and the env's spinal contract; the task layer supplies it (hiercpg.tasks.hierarchy)."""


class DescendingEnv(LeggedEnv):
    """Actions are x_off, z_off of the 4 legs; mu, nu come from the frozen spinal actor."""

    offset_actions = slice(0, 8)
    """The action columns that are the descending policy's (x_off, z_off)."""

    def __init__(self, cfg: DescendingEnvCfg, device: str, load_spinal_actor: SpinalActorLoader) -> None:
        if cfg.observations.terms[: len(cfg.spinal_terms)] != cfg.spinal_terms:
            raise ValueError("the descending observation must start with the spinal observation terms")
        offsets = offset_blocks(cfg.offsets.x_range, cfg.offsets.z_range)
        self.offset_map = ActionMap(offsets, cfg.offsets.action_scale).to(device)
        super().__init__(cfg, device)
        self.spinal_actor = load_spinal_actor(self._obs, self.spinal_map.size, policy_contract(self.spinal_map, None))
        self.spinal_actor.requires_grad_(False)

    @property
    def spinal_obs_columns(self) -> int:
        """How many of the observation's first columns the spinal actor reads (its terms')."""
        return self.obs_layout.slices[self.cfg.spinal_terms[-1].name].stop

    def policy_heads(self) -> tuple[PolicyHead, ...]:
        """The frozen spinal policy on the spinal observation's columns, then the descending one on all."""
        return (
            PolicyHead("spinal", self.spinal_obs_columns, self.spinal_map),
            PolicyHead("descending", self.num_obs, self.offset_map),
        )

    def policy_contract(self) -> dict:
        """The descending policy's: its action map and the height scan."""
        return policy_contract(self.offset_map, self.cfg.height_scan)

    def _apply_actions(self, actions: torch.Tensor) -> None:
        """The frozen spinal actor sets mu, nu; the learned raw output (N, 8) sets x_off, z_off."""
        # no_grad, not inference_mode: torch.compile of this block fails under inference_mode in PyTorch 2.11 (the
        # GPU machine's; pytorch/pytorch#169477), and the frozen actor's weights need no grad either way.
        with torch.no_grad():
            spinal_raw = self.spinal_actor(self._obs)
        self._apply_heads({"spinal": spinal_raw, "descending": actions})

    def _observation_groups(self, noisy: torch.Tensor, delayed: torch.Tensor, clean: torch.Tensor) -> TensorDict:
        """'policy' (the descending input), 'spinal' (the frozen actor's: its first columns), 'critic'.

        The spinal actor sees what it saw in phase 1, noise included while training; cfg.delay picks
        whose inputs are delayed.
        """
        spinal = torch.where(self.delays.spinal.unsqueeze(1), delayed, noisy)
        return TensorDict(
            {
                "policy": torch.where(self.delays.descending.unsqueeze(1), delayed, noisy),
                "spinal": spinal[:, : self.spinal_obs_columns],
                "critic": clean,
            },
            batch_size=[self.num_envs],
            device=self.device,
        )
