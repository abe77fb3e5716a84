"""rsl_rl's Gaussian action distribution, sampled without a host sync.

torch.normal(mean, std) checks std >= 0 on the host, which waits for the GPU: once per rollout step (the
actor samples its action) and once per PPO minibatch. mean + std * N(0, 1) draws from the same Gaussian
(std is clamped positive by the distribution) and queues without waiting.
"""

from __future__ import annotations

import torch
from rsl_rl.modules.distribution import GaussianDistribution


class SyncFreeGaussian(GaussianDistribution):
    """GaussianDistribution whose sample() never reads the GPU."""

    def sample(self) -> torch.Tensor:
        normal = self._distribution
        with torch.no_grad():
            return torch.addcmul(normal.loc, normal.scale, torch.randn_like(normal.loc))
