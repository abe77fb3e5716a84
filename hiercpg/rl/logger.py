"""rsl_rl's Logger with its per-step bookkeeping kept on the device.

rsl_rl's Logger reads every step's finished episodes back to the host (a `nonzero` and two `.cpu()`
calls per step), which stalls the GPU pipeline 24 times an iteration. This one keeps the step's
reward sums and done flags on the device and moves the finished episodes to the same buffers once per
iteration, in the same order, so what it prints and writes is what rsl_rl's would.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from rsl_rl.utils.logger import Logger

EPISODE_PREFIX = "Episode_"
"""extras["log"] entries that are means over the episodes ending in a step (weighted by extras["episodes_ended"])."""


class DeviceLogger(Logger):
    """Logger whose process_env_step never synchronises with the device."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)
        self.before_log: Callable[[], None] | None = None
        """Called at the start of every log() (the runner polls the env's warnings there)."""
        self.after_log: list[Callable[[dict], None]] = []
        """Called after every log() with its keyword arguments (the iteration's times, losses, ...)."""
        self._step_ended: list[torch.Tensor] = []
        self._step_returns: list[torch.Tensor] = []
        self._step_lengths: list[torch.Tensor] = []
        self._step_logs: list[tuple[dict[str, torch.Tensor], torch.Tensor | None]] = []

    def process_env_step(
        self,
        rewards: torch.Tensor,
        dones: torch.Tensor,
        extras: dict,
        intrinsic_rewards: torch.Tensor | None = None,
    ) -> None:
        if intrinsic_rewards is not None:  # RND's extra buffers: rsl_rl's own bookkeeping
            super().process_env_step(rewards, dones, extras, intrinsic_rewards)
            return
        if self.writer is None:
            return
        if "log" in extras:
            self._step_logs.append((extras["log"], extras.get("episodes_ended")))
        self.cur_reward_sum += rewards
        self.cur_episode_length += 1
        ended = dones > 0
        self._step_ended.append(ended)
        self._step_returns.append(self.cur_reward_sum.clone())
        self._step_lengths.append(self.cur_episode_length.clone())
        self.cur_reward_sum.masked_fill_(ended, 0.0)
        self.cur_episode_length.masked_fill_(ended, 0.0)

    def log(self, *args: object, **kwargs: object) -> None:
        if self.before_log is not None:
            self.before_log()
        self._flush_episodes()
        self._flush_step_logs()
        super().log(*args, **kwargs)
        for hook in list(self.after_log):
            hook(kwargs)

    def _flush_episodes(self) -> None:
        """The iteration's finished episodes into rewbuffer/lenbuffer, step by step, env by env (two syncs)."""
        if not self._step_ended:
            return
        ended = torch.stack(self._step_ended).flatten()
        finished = torch.stack([torch.stack(self._step_returns).flatten(), torch.stack(self._step_lengths).flatten()])
        returns, lengths = finished[:, ended][:, -self.rewbuffer.maxlen :].tolist()
        self.rewbuffer.extend(returns)
        self.lenbuffer.extend(lengths)
        self._step_ended, self._step_returns, self._step_lengths = [], [], []

    def _flush_step_logs(self) -> None:
        """One entry per key for rsl_rl's log(): Episode_* means weighted by the episodes that ended each step
        (left out when none did), the others averaged over the steps."""
        if not self._step_logs:
            return
        summary: dict[str, torch.Tensor] = {}
        for key in dict.fromkeys(k for log, _ in self._step_logs for k in log):
            rows = [(log[key], count) for log, count in self._step_logs if key in log]
            values = torch.stack([value for value, _ in rows])
            if key.startswith(EPISODE_PREFIX) and rows[0][1] is not None:
                counts = torch.stack([count for _, count in rows]).to(values.dtype)
                total = counts.sum()
                # NaN where no episode ended; dropped below with the one sync of this summary
                summary[key] = torch.where(total > 0, (values * counts).sum() / total.clamp(min=1.0), torch.nan)
            else:
                summary[key] = values.mean()
        values = torch.stack(list(summary.values())).tolist()
        self.ep_extras = [{k: torch.tensor(v) for k, v in zip(summary, values, strict=True) if v == v}]
        self._step_logs = []
