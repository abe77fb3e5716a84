"""DeviceLogger keeps rsl_rl's bookkeeping on the device and reports what rsl_rl's Logger would."""

from __future__ import annotations

import torch
from rsl_rl.utils.logger import Logger

from hiercpg.rl.config import TrainCfg
from hiercpg.rl.logger import DeviceLogger


def _loggers(num_envs: int) -> tuple[Logger, DeviceLogger]:
    args = dict(
        log_dir=None,
        cfg=TrainCfg().to_rsl_rl(),
        env_cfg={},
        num_envs=num_envs,
        is_distributed=False,
        gpu_world_size=1,
        gpu_global_rank=0,
        device="cpu",
    )
    stock, ours = Logger(**args), DeviceLogger(**args)
    for logger in (stock, ours):
        logger.writer = object()  # "rank 0 logs"; nothing is written in these tests
    return stock, ours


def test_finished_episodes_match_rsl_rl_in_order() -> None:
    stock, ours = _loggers(5)
    generator = torch.Generator().manual_seed(0)
    for _ in range(60):  # more than 100 episodes end: the buffers keep the same last 100
        rewards = torch.randn(5, generator=generator)
        dones = (torch.rand(5, generator=generator) < 0.4).float()
        for logger in (stock, ours):
            logger.process_env_step(rewards, dones, {})
    ours._flush_episodes()
    assert len(stock.rewbuffer) == 100
    assert torch.allclose(torch.tensor(list(ours.rewbuffer)), torch.tensor(list(stock.rewbuffer)))
    assert list(ours.lenbuffer) == list(stock.lenbuffer)
    assert torch.equal(ours.cur_reward_sum, stock.cur_reward_sum)


def test_episode_means_are_weighted_by_the_episodes_that_ended() -> None:
    _, ours = _loggers(4)
    steps = [(0.5, 2.0, 3), (0.0, 7.0, 0), (1.0, 4.0, 1)]  # (Episode_ mean, Sim value, episodes ended)
    for episode_mean, sim_value, count in steps:
        log = {"Episode_Reward/x": torch.tensor(episode_mean), "Sim/y": torch.tensor(sim_value)}
        ours.process_env_step(torch.zeros(4), torch.zeros(4), {"log": log, "episodes_ended": torch.tensor(count)})
    ours._flush_step_logs()
    (summary,) = ours.ep_extras
    assert summary["Episode_Reward/x"].item() == (0.5 * 3 + 1.0 * 1) / 4  # the empty step does not count
    assert abs(summary["Sim/y"].item() - 13.0 / 3) < 1e-6


def test_an_iteration_without_finished_episodes_reports_no_episode_means() -> None:
    _, ours = _loggers(2)
    log = {"Episode_Termination/fall": torch.tensor(0.0), "Sim/y": torch.tensor(1.0)}
    ours.process_env_step(torch.zeros(2), torch.zeros(2), {"log": log, "episodes_ended": torch.tensor(0)})
    ours._flush_step_logs()
    assert list(ours.ep_extras[0]) == ["Sim/y"]
