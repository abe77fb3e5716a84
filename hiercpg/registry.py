"""Task registry: a name maps to (env class, env config factory, train config factory).

Factories build fresh frozen configs on every call, so no caller can change what another sees.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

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


_TASKS: dict[str, Task] = {}


def register(task: Task) -> None:
    """Add a task; names are unique."""
    if task.name in _TASKS:
        raise ValueError(f"task '{task.name}' is already registered")
    _TASKS[task.name] = task


def task_names() -> list[str]:
    """Registered task names, sorted."""
    _load_builtin_tasks()
    return sorted(_TASKS)


def get_task(name: str) -> Task:
    """The task of that name; a ValueError that lists the known tasks otherwise."""
    _load_builtin_tasks()
    if name not in _TASKS:
        raise ValueError(f"unknown task '{name}'; known tasks: {', '.join(task_names())}")
    return _TASKS[name]


def _load_builtin_tasks() -> None:
    import hiercpg.tasks  # noqa: F401  (registers the A1 tasks)
