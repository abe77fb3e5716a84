"""Phase 3: the spinal and descending policies trained together, as one PPO actor with two heads.

Why one PPO over the concatenated action (mu, nu, x_off, z_off) with two heads and one critic: both
policies act on the same reward at the same 100 Hz, so one advantage estimate serves both, and a single
Gaussian over 16 actions keeps rsl_rl's PPO, KL-adaptive step size and storage as they are. The heads keep
the hierarchy's structure, so the result splits back into a spinal and a descending actor:

- the spinal head reads only the spinal observation (the first columns of the descending one), through
  the phase-1 observation normaliser, frozen, so it starts as exactly the phase-1 policy;
- the descending head reads the whole observation through the phase-2 normaliser (updated as usual).

A trust region keeps the gait from collapsing: every spinal-head weight is pulled back towards its
phase-1 value by an L2 penalty `anchor / 2 * |w - w_1|^2`, added to the gradient (a backward hook), so
PPO's loss and rsl_rl's update stay untouched.
"""

from __future__ import annotations

import torch
from rsl_rl.models import MLPModel
from rsl_rl.modules import MLP
from tensordict import TensorDict
from torch import nn

from hiercpg.rl.checkpoints import load_safe
from hiercpg.rl.config import TrainCfg

SPINAL_ACTIONS = 8


def _anchor_name(param_name: str) -> str:
    """The buffer holding a spinal-head parameter's phase-1 value (buffer names take no dots)."""
    return f"spinal_anchor_{param_name.replace('.', '_')}"


class TwoHeads(nn.Module):
    """cat(spinal(latent[:, :k]), descending(latent[:, k:])): the means of the 16 actions."""

    def __init__(self, spinal: nn.Module, descending: nn.Module, spinal_columns: int) -> None:
        super().__init__()
        self.spinal, self.descending, self.spinal_columns = spinal, descending, spinal_columns

    def forward(self, latent: torch.Tensor) -> torch.Tensor:
        k = self.spinal_columns
        return torch.cat([self.spinal(latent[..., :k]), self.descending(latent[..., k:])], dim=-1)


class JointActor(MLPModel):
    """MLPModel whose MLP is TwoHeads, started from a spinal and a descending actor file."""

    def __init__(
        self,
        obs: TensorDict,
        obs_groups: dict[str, list[str]],
        obs_set: str,
        output_dim: int,
        spinal_checkpoint: str,
        descending_checkpoint: str,
        anchor: float,
        hidden_dims: tuple[int, ...] | list[int] = (512, 256, 128),
        activation: str = "elu",
        obs_normalization: bool = True,
        distribution_cfg: dict | None = None,
    ) -> None:
        # Normalisation always on (obs_normalization is rsl_rl's argument): both heads come with normalisers.
        super().__init__(obs, obs_groups, obs_set, output_dim, hidden_dims, activation, True, distribution_cfg)
        spinal_columns = obs["spinal"].shape[-1]
        self.spinal_normalizer = type(self.obs_normalizer)(spinal_columns)
        spinal = MLP(spinal_columns, SPINAL_ACTIONS, hidden_dims, activation)
        descending = MLP(self.obs_dim, output_dim - SPINAL_ACTIONS, hidden_dims, activation)
        self.mlp = TwoHeads(spinal, descending, spinal_columns)
        self._load_heads(spinal_checkpoint, descending_checkpoint)
        self.spinal_normalizer.eval()  # phase 1's statistics, kept: the head they belong to is anchored
        self.anchor = anchor
        for name, param in spinal.named_parameters():
            buffer = _anchor_name(name)
            self.register_buffer(buffer, param.detach().clone())
            # The buffer is looked up when the hook runs: .to(device) replaces buffers (parameters stay).
            param.register_hook(lambda grad, p=param, b=buffer: grad + self.anchor * (p.detach() - getattr(self, b)))

    def _load_heads(self, spinal_checkpoint: str, descending_checkpoint: str) -> None:
        """Weights, normalisers and action stds of both actors (checked sizes; std types must match)."""
        std_name = self._std_name()
        stds = []
        for path, head, normalizer in (
            (spinal_checkpoint, self.mlp.spinal, self.spinal_normalizer),
            (descending_checkpoint, self.mlp.descending, self.obs_normalizer),
        ):
            state = load_safe(path, map_location="cpu")["actor_state_dict"]
            head.load_state_dict({k.removeprefix("mlp."): v for k, v in state.items() if k.startswith("mlp.")})
            normalizer.load_state_dict(
                {k.removeprefix("obs_normalizer."): v for k, v in state.items() if k.startswith("obs_normalizer.")}
            )
            stds.append(state[f"distribution.{std_name}"])
        with torch.no_grad():
            getattr(self.distribution, std_name).copy_(torch.cat(stds))

    def get_latent(
        self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state: object = None
    ) -> torch.Tensor:
        full = torch.cat([obs[group] for group in self.obs_groups], dim=-1)
        spinal = self.spinal_normalizer(full[..., : self.mlp.spinal_columns])
        return torch.cat([spinal, self.obs_normalizer(full)], dim=-1)

    def _std_name(self) -> str:
        """The distribution's std parameter: "std_param" (scalar std type) or "log_std_param"."""
        return "std_param" if self.distribution.std_type == "scalar" else "log_std_param"

    def spinal_drift(self) -> torch.Tensor:
        """|w - w_1| over the spinal head's weights: how far the trust region let the gait move."""
        squares = [
            (param.detach() - getattr(self, _anchor_name(name))).square().sum()
            for name, param in self.mlp.spinal.named_parameters()
        ]
        return torch.stack(squares).sum().sqrt()

    def split(self, obs: TensorDict, train_cfg: TrainCfg) -> tuple[MLPModel, MLPModel]:
        """The spinal and the descending actor this one is made of (for export, sim2sim and play of either)."""
        from hiercpg.rl.policy import make_actor

        std_name = self._std_name()
        std = getattr(self.distribution, std_name).detach()
        actors = []
        for group, head, normalizer, stds in (
            ("spinal", self.mlp.spinal, self.spinal_normalizer, std[:SPINAL_ACTIONS]),
            ("policy", self.mlp.descending, self.obs_normalizer, std[SPINAL_ACTIONS:]),
        ):
            actor = make_actor(obs, [group], stds.numel(), train_cfg.with_plain_actor()).to(std.device)
            actor.mlp.load_state_dict(head.state_dict())
            actor.obs_normalizer.load_state_dict(normalizer.state_dict())
            with torch.no_grad():
                getattr(actor.distribution, std_name).copy_(stds)
            actors.append(actor.eval())
        return actors[0], actors[1]

    def as_jit(self) -> nn.Module:
        raise NotImplementedError("a joint actor exports as its two actors: python -m hiercpg.export --task a1_joint")
