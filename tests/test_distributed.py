"""Per-rank setup of multi-GPU training (the logic only: no GPU needed)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from hiercpg import ROOT_DIR
from hiercpg.cli import UsageError
from hiercpg.rl.distributed import rank_setup

TORCHRUN_RANK_3 = {"WORLD_SIZE": "4", "RANK": "3", "LOCAL_RANK": "1"}


def test_each_rank_gets_its_gpu_and_seed() -> None:
    rank = rank_setup(True, None, seed=7, environ=TORCHRUN_RANK_3)
    assert (rank.rank, rank.local_rank, rank.world_size) == (3, 1, 4)
    assert rank.device == "cuda:1" and rank.seed == 10 and not rank.is_main
    main = rank_setup(True, "cuda", seed=7, environ={"WORLD_SIZE": "4", "RANK": "0", "LOCAL_RANK": "0"})
    assert main.is_main and main.device == "cuda:0" and main.seed == 7


def test_single_process_is_unchanged() -> None:
    single = rank_setup(False, "cpu", seed=5, environ={})
    assert single.is_main and single.world_size == 1 and single.device == "cpu" and single.seed == 5


@pytest.mark.parametrize(
    ("distributed", "device", "environ", "message"),
    [
        (True, None, {}, "launch with torchrun"),
        (False, None, TORCHRUN_RANK_3, "add --distributed"),
        (True, "cuda:0", TORCHRUN_RANK_3, "puts rank 3 on cuda:1"),
        (True, "cpu", TORCHRUN_RANK_3, "drop --device cpu"),
    ],
)
def test_inconsistent_launches_are_refused(distributed: bool, device: str | None, environ: dict, message: str) -> None:
    with pytest.raises(UsageError, match=message):
        rank_setup(distributed, device, seed=1, environ=environ)


def test_distributed_without_torchrun_is_a_one_line_error(tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, str(ROOT_DIR / "train.py"), "--distributed", "--log_root", str(tmp_path)],
        capture_output=True,
        text=True,
        cwd=ROOT_DIR,
        timeout=300,
    )
    assert result.returncode == 2 and "launch with torchrun" in result.stderr
    assert not any(tmp_path.iterdir())
