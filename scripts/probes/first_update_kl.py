"""Probe: the KL between the rollout's policy and the one being optimised, at every PPO minibatch of a short run,
with the learning rate it was taken at (what rsl_rl's adaptive schedule reacts to).

    python scripts/probes/first_update_kl.py TRAIN_FLAGS...

e.g. a new run from a trained actor and critic, with and without the actor held for its first updates:

    P=resources/policies
    python scripts/probes/first_update_kl.py --headless --device cpu --task a1_descending_climb --num_envs 64 \
        --max_iterations 4 --actor_checkpoint $P/a1_descending_climb.pt \
        --critic_checkpoint $P/beyond/a1_descending_climb_delayent_critic.pt --critic_warmup 0 \
        --log_root /tmp/kl_probe

(delayent's critic left the tree in session 37: `git show 7e2e0b5f3ff7:resources/policies/beyond/\
a1_descending_climb_delayent_critic.pt > /tmp/delayent_critic.pt` restores it.)

Prints the largest KL and the learning rate of each update (held updates are discarded afterwards, but the
optimiser and the schedule saw them). On the CPU: on CUDA the default PPO replays its minibatches as a graph,
which this probe's host reads would break; add `--ppo hiercpg.rl.ppo:SyncFreePPO` there.
"""

from __future__ import annotations

import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import train
from hiercpg.rl import ppo


def main() -> None:
    updates: list[list[tuple[float, float]]] = []  # per update: (kl, learning rate) of each minibatch
    adapt, update = ppo.SyncFreePPO._adapt_learning_rate, ppo.SyncFreePPO.update

    def recording_adapt(self, old_params, params) -> None:
        with torch.no_grad():
            kl = self.actor.get_kl_divergence(old_params, params).mean().item()
        updates[-1].append((kl, self._lr.item()))
        adapt(self, old_params, params)

    def recording_update(self) -> dict[str, float]:
        updates.append([])
        return update(self)

    ppo.SyncFreePPO._adapt_learning_rate = recording_adapt
    ppo.SyncFreePPO.update = recording_update
    run_dir = train.main(sys.argv[1:])
    print(f"run: {run_dir}")
    print("update  largest KL  lr at its first minibatch  lr at its last")
    for index, minibatches in enumerate(updates):
        kl = max(k for k, _ in minibatches)
        print(f"{index:6d}  {kl:10.4f}  {minibatches[0][1]:25.3g}  {minibatches[-1][1]:.3g}")


if __name__ == "__main__":
    main()
