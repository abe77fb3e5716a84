"""What the training log says about the episodes that end: Episode_Termination/* shares, on the device."""

from __future__ import annotations

import itertools

import torch

from hiercpg.envs.config import FALL_CAUSES


def vx_bands(vx_range: tuple[float, float], count: int = 3) -> list[tuple[float, float]]:
    """The commanded forward speed's range cut into `count` equal bands (none for a fixed command)."""
    low, high = vx_range
    if high <= low:
        return []
    bounds = [low + (high - low) * i / count for i in range(count + 1)]
    return list(itertools.pairwise(bounds))


def termination_shares(
    done: torch.Tensor,
    time_outs: torch.Tensor,
    causes: torch.Tensor,
    vx: torch.Tensor,
    bands: list[tuple[float, float]],
) -> dict[str, torch.Tensor]:
    """Shares of the episodes ending now (done (N,) as 0/1 floats): timed out, fallen, fallen by each cause
    (causes may coincide), and per band of the commanded vx the share of that band's ended episodes that fell
    (Episode_Termination/fall_vx_<low>-<high>; which speeds the policy falls at)."""
    denominator = done.sum().clamp(min=1.0)
    fell = done * (1.0 - time_outs.float())
    timed_out = (done * time_outs.float()).sum() / denominator
    shares = {"Episode_Termination/time_out": timed_out, "Episode_Termination/fall": 1.0 - timed_out}
    for column, cause in enumerate(FALL_CAUSES):
        shares[f"Episode_Termination/fall_{cause}"] = (fell * causes[:, column].float()).sum() / denominator
    for low, high in bands:
        ended = done * ((vx >= low) & (vx <= high)).float()
        shares[f"Episode_Termination/fall_vx_{low:.2f}-{high:.2f}"] = (fell * ended).sum() / ended.sum().clamp(min=1.0)
    return shares
