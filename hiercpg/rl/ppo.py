"""rsl_rl's PPO with an update that reads the GPU once, at its end, instead of about five times per minibatch.

rsl_rl's update reads three losses back to the host per minibatch (`.item()`) and decides the KL-adaptive
learning rate in Python (comparisons of a device tensor): ~100 host syncs per update at 5 epochs x 4
minibatches, each of which drains the GPU's queue and leaves it idle while the CPU launches the next
minibatch. Here the losses are summed on the device and the learning rate is a one-element device tensor
that fused Adam reads, so the CPU queues the whole update ahead of the GPU. The arithmetic is rsl_rl's
(tests/test_ppo.py runs both on the same rollout); recurrent models, RND and symmetry stay with rsl_rl's PPO.
"""

from __future__ import annotations

import torch
from rsl_rl.algorithms import PPO
from rsl_rl.storage.rollout_storage import RolloutStorage


class SyncFreePPO(PPO):
    """PPO whose update queues every minibatch without waiting for the GPU (same losses and schedule)."""

    def __init__(self, actor, critic, storage, **kwargs) -> None:
        super().__init__(actor, critic, storage, **kwargs)
        if self.rnd or self.symmetry or actor.is_recurrent or critic.is_recurrent:
            raise ValueError("SyncFreePPO trains feed-forward actors without RND or symmetry; use rsl_rl's PPO")
        self._place_learning_rate_on_device(self.learning_rate)

    def _place_learning_rate_on_device(self, learning_rate: float) -> None:
        """One device tensor as every group's lr (fused Adam reads a tensor lr without a host copy)."""
        if not isinstance(self.optimizer, torch.optim.Adam | torch.optim.AdamW):
            raise ValueError(f"SyncFreePPO needs optimizer 'adam' or 'adamw', not {type(self.optimizer).__name__}")
        self._lr = torch.tensor(float(learning_rate), device=self.device)
        for group in self.optimizer.param_groups:
            group.update(lr=self._lr, fused=True, foreach=None)
        for state in self.optimizer.state.values():  # steps restored by a resume sit on the CPU unless fused
            if "step" in state:
                state["step"] = state["step"].to(self.device, torch.float32)
        self.learning_rate = float(learning_rate)

    def load(self, loaded_dict: dict, load_cfg: dict | None, strict: bool) -> bool:
        """rsl_rl's load; the restored learning rate (a float in rsl_rl's checkpoints) back on the device."""
        resumed = super().load(loaded_dict, load_cfg, strict)
        self._place_learning_rate_on_device(float(self.optimizer.param_groups[0]["lr"]))
        return resumed

    def update(self) -> dict[str, float]:
        """Optimisation epochs over the stored rollout; mean losses (one host read, after the last minibatch)."""
        means = self.update_on_device()
        value, surrogate, entropy, learning_rate = means.tolist()
        self.learning_rate = learning_rate
        return {"value": value, "surrogate": surrogate, "entropy": entropy}

    def update_on_device(self) -> torch.Tensor:
        """The update without a host read: (mean value loss, surrogate loss, entropy, learning rate after).

        Apart from the minibatches, rsl_rl's observation normalisers each copy their batch size to the GPU
        (two small copies per update)."""
        sums = self.optimise_minibatches()
        obs = self.storage.observations.flatten(0, 1)
        self.actor.update_normalization(obs)
        self.critic.update_normalization(obs)
        self.storage.clear()
        return torch.cat([sums / (self.num_learning_epochs * self.num_mini_batches), self._lr.view(1)])

    def optimise_minibatches(self) -> torch.Tensor:
        """PPO's epochs over the stored rollout, queued without waiting: the summed (value loss, surrogate
        loss, entropy) of all minibatches."""
        sums = torch.zeros(3, device=self.device)
        batches = self.storage.mini_batch_generator(self.num_mini_batches, self.num_learning_epochs)
        for batch in batches:
            losses, loss = self._losses(batch)
            self.optimizer.zero_grad()
            loss.backward()
            if self.is_multi_gpu:
                self.reduce_parameters()
            torch.nn.utils.clip_grad_norm_(self.actor.parameters(), self.max_grad_norm)
            torch.nn.utils.clip_grad_norm_(self.critic.parameters(), self.max_grad_norm)
            self.optimizer.step()
            sums += losses.detach()
        return sums

    def _losses(self, batch: RolloutStorage.Batch) -> tuple[torch.Tensor, torch.Tensor]:
        """((value loss, surrogate loss, mean entropy), the loss to minimise) of one minibatch; adapts the lr."""
        if self.normalize_advantage_per_mini_batch:
            with torch.no_grad():
                batch.advantages = (batch.advantages - batch.advantages.mean()) / (batch.advantages.std() + 1e-8)
        device_type = torch.device(self.device).type
        with torch.amp.autocast(device_type=device_type, enabled=self.use_mixed_precision, dtype=torch.bfloat16):
            self.actor(batch.observations, stochastic_output=True)
            log_prob = self.actor.get_output_log_prob(batch.actions)
            values = self.critic(batch.observations)
            entropy = self.actor.output_entropy.mean()
            if self.desired_kl is not None and self.schedule == "adaptive":
                self._adapt_learning_rate(batch.old_distribution_params, self.actor.output_distribution_params)
            ratio = torch.exp(log_prob - torch.squeeze(batch.old_actions_log_prob))
            advantages = torch.squeeze(batch.advantages)
            clipped_ratio = torch.clamp(ratio, 1.0 - self.clip_param, 1.0 + self.clip_param)
            surrogate_loss = torch.max(-advantages * ratio, -advantages * clipped_ratio).mean()
            if self.use_clipped_value_loss:
                value_clipped = batch.values + (values - batch.values).clamp(-self.clip_param, self.clip_param)
                value_loss = torch.max((values - batch.returns).pow(2), (value_clipped - batch.returns).pow(2)).mean()
            else:
                value_loss = (batch.returns - values).pow(2).mean()
            loss = surrogate_loss + self.value_loss_coef * value_loss - self.entropy_coef * entropy
        return torch.stack([value_loss, surrogate_loss, entropy]), loss

    def _adapt_learning_rate(self, old_params: tuple[torch.Tensor, ...], params: tuple[torch.Tensor, ...]) -> None:
        """rsl_rl's KL-adaptive schedule (/1.5 above 2 x desired_kl, x1.5 below half of it), on the device.

        Every rank computes the same rate from the all-reduced KL, so nothing is broadcast."""
        with torch.no_grad():
            kl = self.actor.get_kl_divergence(old_params, params).mean()
            if self.is_multi_gpu:
                torch.distributed.all_reduce(kl, op=torch.distributed.ReduceOp.SUM)
                kl = kl / self.gpu_world_size
            lower = torch.clamp(self._lr / 1.5, min=1e-5)
            higher = torch.clamp(self._lr * 1.5, max=1e-2)
            grow = (kl < self.desired_kl / 2.0) & (kl > 0.0)
            self._lr.copy_(torch.where(kl > self.desired_kl * 2.0, lower, torch.where(grow, higher, self._lr)))
