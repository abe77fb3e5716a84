"""A recipe's training stages inside one run: from a stage's start iteration on, its overrides apply to the
running env (reward parameters) and PPO (entropy bonus), so a two-stage recipe is one launch, and a run
resumed anywhere trains with the settings of the stage its iteration is in."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from hiercpg import overrides
from hiercpg.rl.config import TrainCfg, TrainStage

if TYPE_CHECKING:  # hiercpg.rl needs no env module at run time
    from hiercpg.rl.runner import Runner

STAGE_FIELDS = ("env.rewards.params.", "train.algorithm.entropy_coef")
"""What a stage may change: the fields a running env and PPO take without a rebuild."""


def check_stages(train_cfg: TrainCfg, env_cfg: Any) -> None:
    """A ValueError naming the first stage whose start or overrides cannot apply to these configs."""
    previous = 0
    for number, stage in enumerate(train_cfg.stages, start=2):
        if stage.start <= previous:
            raise ValueError(
                f"training stage {number} starts at iteration {stage.start}; each stage starts after the one "
                f"before it, and stage 2 after iteration 0"
            )
        previous = stage.start
        for item in stage.overrides:
            items = overrides.split([item], ["env", "train"])
            section = "env" if items["env"] else "train"
            if not f"{section}.{items[section][0]}".startswith(STAGE_FIELDS):
                fields = " or ".join(f"{f}..." if f.endswith(".") else f for f in STAGE_FIELDS)
                raise ValueError(f"training stage {number}: '{item}' is not a field a stage can change ({fields})")
            overrides.apply(env_cfg if section == "env" else train_cfg, items[section])


def configs_at(iteration: int, train_cfg: TrainCfg, env_cfg: Any) -> tuple[TrainCfg, Any]:
    """The configs an iteration trains with: those given, with every stage that has started applied in order."""
    for stage in started(train_cfg.stages, iteration):
        items = overrides.split(stage.overrides, ["env", "train"])
        train_cfg, env_cfg = overrides.apply(train_cfg, items["train"]), overrides.apply(env_cfg, items["env"])
    return train_cfg, env_cfg


def started(stages: tuple[TrainStage, ...], iteration: int) -> list[TrainStage]:
    """The stages whose start an iteration has reached (stages run in the order given)."""
    return [stage for stage in stages if stage.start <= iteration]


def follow_stages(runner: Runner, train_cfg: TrainCfg, env_cfg: Any) -> None:
    """Put the runner's env and PPO in the stage of its next iteration now, and again wherever a stage starts
    (train_cfg and env_cfg: the configs the run was built with, before any stage)."""
    if not train_cfg.stages:
        return
    starts = {stage.start for stage in train_cfg.stages}

    def enter(iteration: int) -> None:
        stage_train, stage_env = configs_at(iteration, train_cfg, env_cfg)
        if stage_env.rewards.params != runner.env.cfg.rewards.params:
            runner.env.set_reward_params(stage_env.rewards.params)
        entropy_coef = stage_train.algorithm.entropy_coef
        if entropy_coef != runner.alg.entropy_coef:
            if hasattr(runner.alg, "set_entropy_coef"):  # ours: drops a captured update that holds the old value
                runner.alg.set_entropy_coef(entropy_coef)
            else:  # rsl_rl's own PPO reads the attribute at every minibatch
                runner.alg.entropy_coef = entropy_coef
        print(f"hiercpg: iteration {iteration} trains in {describe(train_cfg.stages, iteration)}", flush=True)

    def after_iteration(logged: dict) -> None:
        if logged["it"] + 1 in starts:  # the configs change only where a stage starts
            enter(logged["it"] + 1)

    enter(runner.current_learning_iteration)
    runner.logger.after_log.append(after_iteration)


def describe(stages: tuple[TrainStage, ...], iteration: int) -> str:
    """Which stage an iteration is in, and what that stage changes."""
    reached = started(stages, iteration)
    if not reached:
        return "stage 1 (the configs as given)"
    return f"stage {len(reached) + 1} ({' '.join(reached[-1].overrides)})"
