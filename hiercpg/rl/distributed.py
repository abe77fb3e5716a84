"""Per-rank setup for multi-GPU training with rsl_rl's distributed mode (torchrun + NCCL).

    torchrun --nproc_per_node=N train.py --task a1_spinal --distributed

Each rank owns its own envs on cuda:<LOCAL_RANK> (warp runs there too), seeds with seed + RANK, and only
rank 0 writes the run folder, checkpoints and logs; rsl_rl all-reduces the gradients over NCCL.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass

from hiercpg.cli import UsageError


@dataclass(frozen=True)
class RankSetup:
    """What one process of a (possibly single-process) run uses."""

    rank: int
    local_rank: int
    world_size: int
    device: str | None
    """None: pick as usual (single process without --distributed)."""
    seed: int

    @property
    def is_main(self) -> bool:
        """Rank 0 writes the run folder, checkpoints and logs."""
        return self.rank == 0


def rank_setup(
    distributed: bool, requested_device: str | None, seed: int, environ: Mapping[str, str] = os.environ
) -> RankSetup:
    """Device and seed of this process; a UsageError for inconsistent flags or launch environment."""
    world_size = int(environ.get("WORLD_SIZE", "1"))
    if not distributed:
        if world_size > 1:
            raise UsageError("launched by torchrun with WORLD_SIZE > 1: add --distributed")
        return RankSetup(0, 0, 1, requested_device, seed)
    if "LOCAL_RANK" not in environ or "RANK" not in environ:
        raise UsageError("--distributed needs torchrun's LOCAL_RANK, RANK and WORLD_SIZE (launch with torchrun)")
    local_rank, rank = int(environ["LOCAL_RANK"]), int(environ["RANK"])
    if requested_device not in (None, "cuda", f"cuda:{local_rank}"):
        raise UsageError(f"--distributed puts rank {rank} on cuda:{local_rank}; drop --device {requested_device}")
    return RankSetup(rank, local_rank, world_size, f"cuda:{local_rank}", seed + rank)


def configure_nccl() -> None:
    """NVLink multicast (NVLS) stays off: on shared hosts it can take every GPU down."""
    os.environ.setdefault("NCCL_NVLS_ENABLE", "0")
    os.environ.setdefault("TORCH_SYMM_MEM_DISABLE_MULTICAST", "1")
