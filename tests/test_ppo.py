"""SyncFreePPO does rsl_rl's PPO update (same losses, parameters and adaptive learning rate) without host reads."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import torch
from rsl_rl.algorithms import PPO
from rsl_rl.models import MLPModel
from rsl_rl.storage import RolloutStorage
from tensordict import TensorDict

from hiercpg.rl.ppo import GraphedPPO, SyncFreePPO

NUM_ENVS, STEPS, NUM_OBS, NUM_ACTIONS = 16, 6, 10, 4
GROUPS = {"actor": ["policy"], "critic": ["policy"]}


def _algorithm(cls: type[PPO], device: str, **changes: object) -> PPO:
    torch.manual_seed(0)
    obs = TensorDict({"policy": torch.zeros(NUM_ENVS, NUM_OBS, device=device)}, batch_size=[NUM_ENVS])
    distribution = {"class_name": "hiercpg.rl.distribution:SyncFreeGaussian", "init_std": 1.0, "std_type": "scalar"}
    actor = MLPModel(obs, GROUPS, "actor", NUM_ACTIONS, (32, 32), obs_normalization=True, distribution_cfg=distribution)
    critic = MLPModel(obs, GROUPS, "critic", 1, (32, 32), obs_normalization=True)
    storage = RolloutStorage("rl", NUM_ENVS, STEPS, obs, [NUM_ACTIONS], device)
    return cls(actor.to(device), critic.to(device), storage, device=device, **changes)


def _rollout_and_update(alg: PPO, seed: int, device: str = "cpu") -> dict[str, float]:
    """The same random rollout for every algorithm given the same seed, then one update."""
    generator = torch.Generator().manual_seed(seed)
    alg.train_mode()
    # In inference mode, as rsl_rl's runner collects: a rollout that built autograd graphs would leave the
    # parameters' gradient accumulators on the default stream, which a CUDA graph capture must not touch.
    with torch.inference_mode():
        for _ in range(STEPS):
            obs = TensorDict({"policy": torch.randn(NUM_ENVS, NUM_OBS, generator=generator).to(device)}, [NUM_ENVS])
            torch.manual_seed(seed)  # the actions' sampling noise
            alg.act(obs)
            rewards = torch.randn(NUM_ENVS, generator=generator).to(device)
            dones = (torch.rand(NUM_ENVS, generator=generator) < 0.1).to(device)
            alg.process_env_step(obs, rewards, dones, {"time_outs": dones & (rewards > 0)})
        alg.compute_returns(obs)
    torch.manual_seed(seed)  # the minibatch permutation
    return alg.update()


def _parameters(alg: PPO) -> torch.Tensor:
    return torch.cat([p.detach().flatten() for p in [*alg.actor.parameters(), *alg.critic.parameters()]])


@pytest.mark.parametrize("cls", [SyncFreePPO, GraphedPPO])  # GraphedPPO: its static-buffer step, eager on a CPU
@pytest.mark.parametrize("desired_kl", [1e-6, 0.01, 10.0])  # the rate falls, does whatever, grows
def test_the_update_matches_rsl_rl_ppo(desired_kl: float, cls: type[PPO]) -> None:
    ours, theirs = _algorithm(cls, "cpu", desired_kl=desired_kl), _algorithm(PPO, "cpu", desired_kl=desired_kl)
    assert torch.equal(_parameters(ours), _parameters(theirs))
    for iteration in range(3):
        if iteration == 2:  # a training stage's new entropy bonus (hiercpg/rl/stages.py)
            ours.set_entropy_coef(0.05)
            theirs.entropy_coef = 0.05
        our_losses, their_losses = _rollout_and_update(ours, iteration), _rollout_and_update(theirs, iteration)
        assert our_losses.keys() == their_losses.keys()
        for key in their_losses:
            assert our_losses[key] == pytest.approx(their_losses[key], rel=1e-4, abs=1e-6), key
        assert ours.learning_rate == pytest.approx(theirs.learning_rate, rel=1e-5)
        assert torch.allclose(_parameters(ours), _parameters(theirs), rtol=1e-4, atol=1e-5)
        assert torch.equal(ours.actor.obs_normalizer.mean, theirs.actor.obs_normalizer.mean)
    if desired_kl != 0.01:  # the schedule moved the rate, and both moved it the same way
        assert ours.learning_rate != pytest.approx(1e-3)


def test_tensors_rebound_after_a_capture_are_written_back_into_the_captured_ones() -> None:
    alg = _algorithm(GraphedPPO, "cpu")
    _rollout_and_update(alg, 0)
    normalizer = alg.actor.obs_normalizer
    alg._captured_tensors = alg._tensors_read()  # what a capture records
    captured_std = normalizer._std
    _rollout_and_update(alg, 1)  # rsl_rl's normaliser update assigns a new _std tensor
    assert normalizer._std is not captured_std
    new_std = normalizer._std.clone()
    alg._keep_captured_tensors()
    assert normalizer._std is captured_std and torch.equal(captured_std, new_std)


def test_graphed_ppo_acts_without_autograd_whoever_calls() -> None:
    """A rollout step outside inference mode must leave no autograd graph behind in the actor (its
    gradient accumulators would stay on the caller's CUDA stream and break the capture)."""
    obs = TensorDict({"policy": torch.randn(NUM_ENVS, NUM_OBS)}, [NUM_ENVS])
    graphed, plain = _algorithm(GraphedPPO, "cpu"), _algorithm(SyncFreePPO, "cpu")
    for alg in (graphed, plain):
        torch.manual_seed(0)
        alg.act(obs)
    assert plain.actor.distribution._distribution.loc.grad_fn is not None  # what the override prevents
    assert graphed.actor.distribution._distribution.loc.grad_fn is None
    assert torch.equal(graphed.transition.actions, plain.transition.actions)
    assert torch.equal(graphed.transition.actions_log_prob, plain.transition.actions_log_prob)


def test_a_resume_from_an_rsl_rl_checkpoint_keeps_the_rate_on_the_device(tmp_path: Path) -> None:
    theirs = _algorithm(PPO, "cpu", desired_kl=1e-6)
    _rollout_and_update(theirs, 0)
    ours = _algorithm(SyncFreePPO, "cpu", desired_kl=1e-6)
    ours.load(copy.deepcopy(theirs.save()), None, True)
    assert ours.learning_rate == pytest.approx(theirs.learning_rate)
    assert all(group["lr"] is ours._lr for group in ours.optimizer.param_groups)
    _rollout_and_update(ours, 1)
    _rollout_and_update(theirs, 1)
    assert torch.allclose(_parameters(ours), _parameters(theirs), rtol=1e-4, atol=1e-5)


def test_other_optimizers_and_extensions_are_refused() -> None:
    with pytest.raises(ValueError, match="optimizer 'adam' or 'adamw'"):
        _algorithm(SyncFreePPO, "cpu", optimizer="sgd")


@pytest.mark.gpu
def test_the_graphed_update_matches_the_eager_one_on_the_gpu() -> None:
    torch.backends.cuda.matmul.allow_tf32 = False
    graphed, eager = _algorithm(GraphedPPO, "cuda"), _algorithm(SyncFreePPO, "cuda")
    for iteration in range(6):  # eager warm-up, capture, two replays; a new entropy bonus: capture, replay
        if iteration == 4:
            graphed.set_entropy_coef(0.05)
            eager.set_entropy_coef(0.05)
        graphed_losses, eager_losses = (
            _rollout_and_update(graphed, iteration, "cuda"),
            _rollout_and_update(eager, iteration, "cuda"),
        )
        for key in eager_losses:
            assert graphed_losses[key] == pytest.approx(eager_losses[key], rel=1e-4, abs=1e-6), (iteration, key)
        assert torch.allclose(_parameters(graphed), _parameters(eager), rtol=1e-4, atol=1e-5), iteration
    assert graphed._graph is not None  # the last update replayed the step captured after the change
    assert torch.equal(graphed.actor.obs_normalizer._std, eager.actor.obs_normalizer._std)


@pytest.mark.gpu
@pytest.mark.parametrize("cls", [SyncFreePPO, GraphedPPO])
def test_the_update_reads_nothing_back_from_the_gpu(cls: type[PPO]) -> None:
    alg = _algorithm(cls, "cuda")
    for iteration in range(2):  # lazy state and kernels; GraphedPPO captures in its second update
        _rollout_and_update(alg, iteration, "cuda")
    obs = TensorDict({"policy": torch.randn(NUM_ENVS, NUM_OBS, device="cuda")}, [NUM_ENVS])
    rewards, dones = torch.zeros(NUM_ENVS, device="cuda"), torch.zeros(NUM_ENVS, dtype=torch.bool, device="cuda")
    torch.cuda.set_sync_debug_mode("error")
    try:  # the rollout's sampling and every minibatch of the update
        with torch.inference_mode():
            for _ in range(STEPS):
                alg.act(obs)
                alg.process_env_step(obs, rewards, dones, {"time_outs": dones})
            alg.compute_returns(obs)
        alg.optimise_minibatches()
    finally:
        torch.cuda.set_sync_debug_mode("default")


def test_the_sync_free_gaussian_samples_the_same_distribution() -> None:
    from rsl_rl.modules.distribution import GaussianDistribution

    from hiercpg.rl.distribution import SyncFreeGaussian

    torch.manual_seed(0)
    ours, theirs = SyncFreeGaussian(3, init_std=0.5), GaussianDistribution(3, init_std=0.5)
    mean = torch.tensor([[0.0, 1.0, -2.0]]).expand(200_000, 3)
    ours.update(mean)
    theirs.update(mean)
    a, b = ours.sample(), theirs.sample()
    assert torch.allclose(a.mean(0), b.mean(0), atol=0.01) and torch.allclose(a.mean(0), mean[0], atol=0.01)
    assert torch.allclose(a.std(0), torch.full((3,), 0.5), atol=0.01)
    assert not a.requires_grad
