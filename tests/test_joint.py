"""Phase 3: the joint actor starts as the two policies it is built from, and its trust region pulls back."""

from __future__ import annotations

from pathlib import Path

import torch
from rsl_rl.models import MLPModel
from tensordict import TensorDict

from hiercpg.rl.config import TrainCfg
from hiercpg.rl.joint_actor import JointActor
from tests.conftest import random_actor_file


def _obs(n: int = 5) -> TensorDict:
    policy = torch.randn(n, 30)
    return TensorDict({"policy": policy, "spinal": policy[:, :12].clone()}, batch_size=[n])


def _joint(tmp_path: Path, anchor: float = 0.5):
    obs = _obs()
    spinal = random_actor_file(tmp_path / "spinal.pt", obs["spinal"], ["spinal"], "a1_spinal", seed=1)
    descending = random_actor_file(tmp_path / "desc.pt", obs["policy"], ["policy"], "a1_descending", seed=2)
    distribution = {"class_name": "GaussianDistribution", "init_std": 1.0, "std_type": "scalar"}
    joint = JointActor(
        obs,
        {"actor": ["policy"]},
        "actor",
        16,
        spinal_checkpoint=str(tmp_path / "spinal.pt"),
        descending_checkpoint=str(tmp_path / "desc.pt"),
        anchor=anchor,
        distribution_cfg=distribution,
    )
    return joint, spinal, descending, obs


def test_the_joint_actor_starts_as_the_spinal_and_descending_actors(tmp_path: Path) -> None:
    joint, spinal, descending, obs = _joint(tmp_path)
    with torch.no_grad():
        expected = torch.cat([spinal(obs), descending(obs)], dim=1)
        assert torch.allclose(joint(obs), expected, atol=1e-6)
    stds = torch.cat([spinal.distribution.std_param, descending.distribution.std_param])
    assert torch.equal(joint.distribution.std_param.detach(), stds)


def test_the_spinal_normaliser_keeps_phase_1_statistics(tmp_path: Path) -> None:
    joint, spinal, _, obs = _joint(tmp_path)
    joint.train()
    before = joint.obs_normalizer.mean
    joint.update_normalization(TensorDict({"policy": 10.0 + obs["policy"]}, batch_size=[5]))
    assert torch.equal(joint.spinal_normalizer.mean, spinal.obs_normalizer.mean)
    assert not torch.equal(joint.obs_normalizer.mean, before)  # the descending one learns as usual


def test_the_trust_region_pulls_the_spinal_head_back_to_its_phase_1_weights(tmp_path: Path) -> None:
    joint, _, _, obs = _joint(tmp_path, anchor=0.5)
    first = joint.mlp.spinal[0].weight
    with torch.no_grad():
        first.add_(0.2)  # moved away from the anchor
    (0.0 * joint(obs).sum()).backward()  # no loss gradient: what is left is the pull
    assert torch.allclose(first.grad, torch.full_like(first, 0.5 * 0.2), atol=1e-6)
    assert joint.mlp.descending[0].weight.grad.abs().max() == 0.0  # the descending head is free
    assert abs(joint.spinal_drift().item() - 0.2 * first.numel() ** 0.5) < 1e-3


def test_the_joint_actor_splits_back_into_two_plain_actors(tmp_path: Path) -> None:
    joint, _, _, obs = _joint(tmp_path)
    with torch.no_grad():
        for param in joint.mlp.parameters():  # trained away from both starting actors
            param.add_(0.01 * torch.randn_like(param))
        spinal, descending = joint.split(obs, TrainCfg())
        assert type(spinal) is MLPModel and type(descending) is MLPModel
        assert torch.allclose(torch.cat([spinal(obs), descending(obs)], dim=1), joint(obs), atol=1e-6)


def test_the_pull_reads_the_anchor_the_module_holds_now(tmp_path: Path) -> None:
    # .to(device) replaces buffers with new tensors; the hook must use those, not the ones it was made with.
    joint, _, _, obs = _joint(tmp_path, anchor=0.5)
    joint.spinal_anchor_0_weight = joint.spinal_anchor_0_weight + 0.2  # a replaced buffer, as .to() makes
    (0.0 * joint(obs).sum()).backward()
    first = joint.mlp.spinal[0].weight
    assert torch.allclose(first.grad, torch.full_like(first, -0.5 * 0.2), atol=1e-6)
