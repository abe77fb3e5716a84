"""Task registry: a name maps to (env factory, env config factory, train config factory).

Factories build fresh frozen configs on every call, so no caller can change what another sees. The built-in
A1 tasks register when hiercpg.tasks is imported (which importing this module does first).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from torch import nn

from hiercpg.envs.config import EnvCfg
from hiercpg.envs.legged_env import LeggedEnv
from hiercpg.rl.config import TrainCfg


@dataclass(frozen=True)
class Task:
    """A registered task."""

    name: str
    env_class: type[LeggedEnv]
    make_env_cfg: Callable[[], EnvCfg]
    make_train_cfg: Callable[[], TrainCfg]
    description: str = ""
    env_factory: Callable[[EnvCfg, str], LeggedEnv] | None = None
    """Builds the env from a config and a device (default: env_class(cfg, device)); hierarchical tasks hand
    their env the frozen spinal actor this way (hiercpg.tasks.hierarchy)."""
    head_actors: Callable[[LeggedEnv, nn.Module, TrainCfg], dict[str, nn.Module]] | None = None
    """(env, trained actor, train config) -> the actor of each of env.heads by name (default: the trained actor is
    the one spinal head's); hiercpg.tasks.hierarchy has the phase 2 and 3 ones."""

    def make_env(self, cfg: EnvCfg, device: str) -> LeggedEnv:
        """The task's env for this config on this device."""
        return self.env_factory(cfg, device) if self.env_factory is not None else self.env_class(cfg, device)

    def actors_by_head(self, env: LeggedEnv, actor: nn.Module) -> dict[str, nn.Module]:
        """The actor of each of env.heads, given the task's trained actor (what export and play run)."""
        if self.head_actors is None:
            return {"spinal": actor}
        return self.head_actors(env, actor, self.make_train_cfg())

    @property
    def hierarchical(self) -> bool:
        """Whether the task's policy is a descending policy over a frozen spinal one."""
        return self.env_factory is not None


_TASKS: dict[str, Task] = {}


def register(task: Task) -> None:
    """Add a task; names are unique."""
    if task.name in _TASKS:
        raise ValueError(f"task '{task.name}' is already registered")
    _TASKS[task.name] = task


def task_names() -> list[str]:
    """Registered task names, sorted."""
    return sorted(_TASKS)


def get_task(name: str) -> Task:
    """The task of that name; a ValueError that lists the known tasks otherwise."""
    if name not in _TASKS:
        raise ValueError(f"unknown task '{name}'; known tasks: {', '.join(task_names())}")
    return _TASKS[name]
