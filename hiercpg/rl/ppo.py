"""rsl_rl's PPO with an update that reads the GPU once, at its end, instead of about five times per minibatch.

rsl_rl's update reads three losses back to the host per minibatch (`.item()`) and decides the KL-adaptive
learning rate in Python (comparisons of a device tensor): ~100 host syncs per update at 5 epochs x 4
minibatches, each of which drains the GPU's queue and leaves it idle while the CPU launches the next
minibatch. Here the losses are summed on the device and the learning rate is a one-element device tensor
that fused Adam reads, so the CPU queues the whole update ahead of the GPU. The arithmetic is rsl_rl's
(tests/test_ppo.py runs both on the same rollout); recurrent models, RND and symmetry stay with rsl_rl's PPO.
"""

from __future__ import annotations

import copy
import gc

import torch
from rsl_rl.algorithms import PPO
from rsl_rl.storage.rollout_storage import RolloutStorage
from tensordict import TensorDict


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

    def set_entropy_coef(self, value: float) -> None:
        """The entropy bonus from the next update on (a training stage's)."""
        self.entropy_coef = float(value)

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


class GraphedPPO(SyncFreePPO):
    """SyncFreePPO whose minibatch step (losses, backward, gradient clipping, Adam) replays as one CUDA graph.

    The eager step is a few hundred small kernels per minibatch, each launched from Python: at rsl_rl's
    sizes the CPU takes longer to issue them than the GPU to run them. Each minibatch is gathered as rsl_rl
    gathers it and copied into static buffers that the graph reads; the first update runs eagerly (Adam
    creates its state, cuBLAS its handles), the second captures the step and every later one replays it.
    On a CPU the same static-buffer step runs eagerly. Multi-GPU training and mixed precision stay eager.
    """

    def __init__(self, actor, critic, storage, **kwargs) -> None:
        super().__init__(actor, critic, storage, **kwargs)
        self._static_batch: RolloutStorage.Batch | None = None
        self._sums = torch.zeros(3, device=self.device)
        self._graph: torch.cuda.CUDAGraph | None = None
        self._captured_tensors: list[tuple[torch.nn.Module, str, torch.Tensor]] = []
        self._updates = 0
        self._capture = torch.device(self.device).type == "cuda" and not self.is_multi_gpu
        self._capture = self._capture and not self.use_mixed_precision
        self._stream = torch.cuda.Stream(device=self.device) if self._capture else None

    def act(self, obs: TensorDict) -> torch.Tensor:
        # Without autograd, whoever calls: the actor keeps its last distribution, so a rollout step with
        # autograd on would keep the parameters' gradient accumulators alive on the caller's stream, and
        # capturing a backward pass through them on our side stream fails.
        with torch.no_grad():
            return super().act(obs)

    def _place_learning_rate_on_device(self, learning_rate: float) -> None:
        super()._place_learning_rate_on_device(learning_rate)
        self._graph = None  # a new lr tensor and restored optimizer state: capture again

    def set_entropy_coef(self, value: float) -> None:
        super().set_entropy_coef(value)
        self._graph = None  # the captured step holds the old coefficient: capture again

    def optimise_minibatches(self) -> torch.Tensor:
        if not self._capture:
            return self._replay_minibatches()
        # Warm-up, capture and replays on one side stream of their own, as CUDA graphs of a backward pass
        # need: autograd keeps the stream each parameter's gradient was first made on, and a capture must not
        # touch the legacy default stream.
        main = torch.cuda.current_stream()
        self._stream.wait_stream(main)
        with torch.cuda.stream(self._stream):
            self._updates += 1
            sums = super().optimise_minibatches() if self._updates == 1 else self._replay_minibatches()
        main.wait_stream(self._stream)
        sums.record_stream(main)
        return sums

    def _replay_minibatches(self) -> torch.Tensor:
        """The minibatches through the static buffers (the first update after the warm-up captures)."""
        self._keep_captured_tensors()
        self._sums.zero_()
        for batch in self.storage.mini_batch_generator(self.num_mini_batches, self.num_learning_epochs):
            self._load(batch)
            if not self._capture:
                self._step()
            elif self._graph is None:
                self._graph = self._record()
                self._graph.replay()  # the capture only recorded the step; this minibatch still needs it
            else:
                self._graph.replay()
        return self._sums.clone()

    def _step(self) -> None:
        """One minibatch on the static buffers (what the graph records)."""
        # A shallow copy: per-minibatch advantage normalisation rebinds batch.advantages to a new tensor.
        losses, loss = self._losses(copy.copy(self._static_batch))
        self.optimizer.zero_grad(set_to_none=not self._capture)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.actor.parameters(), self.max_grad_norm)
        torch.nn.utils.clip_grad_norm_(self.critic.parameters(), self.max_grad_norm)
        self.optimizer.step()
        self._sums.add_(losses.detach())

    def _record(self) -> torch.cuda.CUDAGraph:
        for group in self.optimizer.param_groups:
            group["capturable"] = True  # Adam's step count and lr stay on the device inside a graph
        self.optimizer.zero_grad(set_to_none=True)  # the graph allocates the gradients it writes
        graph = torch.cuda.CUDAGraph()
        gc.disable()  # a finalizer freeing tensors during the capture would corrupt the graph's pool
        try:
            with torch.cuda.graph(graph, stream=self._stream):
                self._step()
        finally:
            gc.enable()
        self._captured_tensors = self._tensors_read()
        return graph

    def _tensors_read(self) -> list[tuple[torch.nn.Module, str, torch.Tensor]]:
        """(module, attribute, tensor) of every parameter and buffer of both networks, as they are now."""
        return [
            (module, name, tensor)
            for net in (self.actor, self.critic)
            for module in net.modules()
            for name, tensor in [*module.named_buffers(recurse=False), *module.named_parameters(recurse=False)]
        ]

    def _keep_captured_tensors(self) -> None:
        """Write tensors that were rebound since the capture back into the ones the graph reads.

        rsl_rl's observation normaliser assigns a new `_std` tensor at every update; the graph would
        otherwise keep normalising with the one it saw at capture time."""
        for module, name, captured in self._captured_tensors:
            current = getattr(module, name)
            if current is not captured:
                with torch.no_grad():
                    captured.copy_(current)
                setattr(module, name, captured)

    def _load(self, batch: RolloutStorage.Batch) -> None:
        """Copy a minibatch into the static buffers (made from the first one)."""
        if self._static_batch is None:
            self._static_batch = RolloutStorage.Batch(
                observations=batch.observations.clone(),
                actions=batch.actions.clone(),
                values=batch.values.clone(),
                advantages=batch.advantages.clone(),
                returns=batch.returns.clone(),
                old_actions_log_prob=batch.old_actions_log_prob.clone(),
                old_distribution_params=tuple(p.clone() for p in batch.old_distribution_params),
            )
            return
        static = self._static_batch
        static.observations.update_(batch.observations)
        for name in ("actions", "values", "advantages", "returns", "old_actions_log_prob"):
            getattr(static, name).copy_(getattr(batch, name))
        for target, source in zip(static.old_distribution_params, batch.old_distribution_params, strict=True):
            target.copy_(source)


def check_ppo_class(name: str) -> type[PPO]:
    """The PPO class a config's `class_name` names, or a ValueError that says what is wrong with the name."""
    from rsl_rl.utils import resolve_callable

    try:
        cls = resolve_callable(name)
    except (ImportError, AttributeError, ValueError, TypeError) as error:
        raise ValueError(f"PPO class '{name}' cannot be found ({error})") from None
    if not (isinstance(cls, type) and issubclass(cls, PPO)):
        raise ValueError(f"'{name}' is not a PPO class (rsl_rl.algorithms.PPO or a subclass)")
    return cls
