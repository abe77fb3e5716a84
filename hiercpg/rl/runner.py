"""rsl_rl's OnPolicyRunner with safe checkpoints, hiercpg run folders and a logger that does not stall the GPU."""

from __future__ import annotations

import dataclasses
import datetime
import enum
import functools
import json
import time
from pathlib import Path
from typing import TYPE_CHECKING

import torch
from rsl_rl.runners import OnPolicyRunner
from rsl_rl.utils import resolve_callable

from hiercpg.rl.checkpoints import (
    CheckpointError,
    check_compatible,
    check_contract,
    load_safe,
    load_tensors,
    save_atomic,
)
from hiercpg.rl.logger import DeviceLogger

if TYPE_CHECKING:  # hiercpg.rl needs no env module at run time (envs import rl, not the other way round)
    from hiercpg.envs.legged_env import LeggedEnv


class Runner(OnPolicyRunner):
    """Writes checkpoints atomically, tagged with the task; loads only plain-tensor checkpoints."""

    def __init__(
        self,
        env: LeggedEnv,
        train_cfg: dict,
        task: str,
        log_dir: str | None,
        device: str,
        launch_time: float | None = None,
    ) -> None:
        self.task = task
        ppo_class = with_update_hooks(resolve_callable(train_cfg["algorithm"]["class_name"]))
        algorithm = dict(train_cfg["algorithm"], class_name=ppo_class)
        train_cfg = {**train_cfg, "algorithm": algorithm}
        if train_cfg.get("tf32") and device.startswith("cuda"):
            torch.set_float32_matmul_precision("high")  # TF32 for the MLPs' matmuls (process-wide)
        super().__init__(env, train_cfg, log_dir=log_dir, device=device)
        self.logger = DeviceLogger(
            log_dir=log_dir,
            cfg=self.cfg,
            env_cfg=env.cfg,
            num_envs=env.num_envs,
            is_distributed=self.is_distributed,
            gpu_world_size=self.gpu_world_size,
            gpu_global_rank=self.gpu_global_rank,
            device=self.device,
        )
        self.logger.before_log = env.poll_overflow
        if launch_time is not None:
            self._report_first_iteration(launch_time)

    def _report_first_iteration(self, launch_time: float) -> None:
        """Print, once, how long after launch the first iteration finished (compile time included)."""

        def report(_: dict) -> None:
            print(f"hiercpg: first iteration finished {time.time() - launch_time:.1f} s after launch", flush=True)
            self.logger.after_log.remove(report)

        self.logger.after_log.append(report)

    def save(self, path: str, infos: dict | None = None) -> None:
        """Save models, optimizer and iteration; the write is atomic."""
        data = self.alg.save()
        data["iter"] = self.current_learning_iteration
        data["env_state"] = self.env.training_state()
        data["infos"] = {
            "task": self.task,
            "num_obs": self.env.num_obs,
            "num_actions": self.env.num_actions,
            "contract": self.env.policy_contract(),
            **(infos or {}),
        }
        save_atomic(data, path)
        self.logger.save_model(path, self.current_learning_iteration)

    def load(
        self, path: str, load_cfg: dict | None = None, strict: bool = True, map_location: str | None = None
    ) -> dict:
        """Resume from a checkpoint of the same task and sizes (iteration, optimizer and normalisers included)."""
        data = load_safe(path, map_location=map_location or self.device)
        check_compatible(data, path, self.task, self.env.num_obs, self.env.num_actions)
        check_contract(data, path, self.env.policy_contract())
        if self.alg.load(data, load_cfg, strict):
            self.current_learning_iteration = data["iter"] + 1
        if data.get("env_state"):
            self.env.load_training_state(data["env_state"])
        return data.get("infos") or {}

    def load_critic(self, state: dict[str, torch.Tensor], source: str) -> None:
        """Start the value function (weights and observation normaliser) from another run's critic (state, from
        checkpoints.critic_state(source)), e.g. phase 3 from its phase-2 run, so the first updates do not rest
        on a random baseline."""
        _load_same_shapes(self.alg.critic, state, "critic", source)

    def load_actor(self, state: dict[str, torch.Tensor], source: str) -> None:
        """Start the actor (weights, observation normaliser, action std) from an exported actor file or a
        model_<N>.pt of this task (state: its actor_state_dict, checked by the caller with check_compatible
        and check_contract): a new run that goes on from a policy whose training folder is gone."""
        _load_same_shapes(self.alg.actor, state, "actor", source)

    def hold_actor(self, iterations: int) -> None:
        """For the next `iterations` PPO updates, put the actor's weights back after each update, so only the
        critic learns: a fresh critic's first advantages are noise that would drag a trained actor off."""
        self.alg.held_actor_updates = iterations


class _UpdateHooks:
    """What the runner adds to every PPO update, mixed into the run's PPO class (with_update_hooks)."""

    held_actor_updates = 0
    """Updates left in which the actor's weights are put back afterwards (Runner.hold_actor)."""

    def update(self) -> dict:
        held = self.held_actor_updates > 0
        kept = [p.detach().clone() for p in self.actor.parameters()] if held else []
        losses = super().update()
        with torch.no_grad():
            # rsl_rl clamps the std when it builds the distribution, which passes no gradient: a parameter pushed
            # past the cap by the entropy bonus would stay there for good. Project the parameter itself.
            distribution = self.actor.distribution
            if distribution.std_type == "scalar":
                distribution.std_param.clamp_(*distribution.std_range)
            else:
                distribution.log_std_param.clamp_(*distribution.log_std_range)
            for param, value in zip(self.actor.parameters(), kept, strict=False):  # a held update: as it was
                param.copy_(value)
        self.held_actor_updates -= int(held)
        return losses


@functools.cache
def with_update_hooks(ppo_class: type) -> type:
    """ppo_class with the runner's update hooks: a subclass, made once per class."""
    return type(f"{ppo_class.__name__}WithUpdateHooks", (_UpdateHooks, ppo_class), {})


def _load_same_shapes(module: torch.nn.Module, state: dict[str, torch.Tensor], name: str, source: str) -> None:
    """load_state_dict, refusing a state whose names or shapes differ from the module's with one line."""
    own = module.state_dict()
    if {k: v.shape for k, v in state.items()} != {k: v.shape for k, v in own.items()}:
        raise CheckpointError(f"the {name} in '{source}' has other layer sizes than this task's {name}")
    module.load_state_dict(state)


_RUN_STAMP = "%Y-%m-%d_%H-%M-%S"
_RUN_STAMP_LENGTH = len(datetime.datetime(2000, 1, 1).strftime(_RUN_STAMP))  # fixed width


def new_run_dir(log_root: Path, run_name: str = "") -> Path:
    """logs/<task>/<date>_<time>[_<run_name>]/, created fresh; an existing name gets a numeric suffix."""
    stamp = datetime.datetime.now().strftime(_RUN_STAMP)
    base = f"{stamp}_{run_name}" if run_name else stamp
    log_root.mkdir(parents=True, exist_ok=True)
    for suffix in range(1000):
        path = log_root / (base if suffix == 0 else f"{base}_{suffix}")
        try:
            path.mkdir()
            return path
        except FileExistsError:
            continue
    raise RuntimeError(f"could not create a fresh run folder under {log_root}")


def run_name_of(run_dir: Path) -> str:
    """The --run_name part of a folder new_run_dir made ('' for a folder it did not make)."""
    stamp, rest = run_dir.name[:_RUN_STAMP_LENGTH], run_dir.name[_RUN_STAMP_LENGTH:]
    try:
        datetime.datetime.strptime(stamp, _RUN_STAMP)
    except ValueError:
        return ""
    return rest[1:] if rest.startswith("_") else ""


def output_dir(checkpoint: Path, task: str, what: str) -> Path:
    """Where a tool writes what it derives from a checkpoint (videos, exports): beside it when it lies in a
    run folder under logs/, else (a committed policy, a file elsewhere) in a fresh logs/<task>/<what>/<stamp>/,
    never into the source tree."""
    from hiercpg import LOGS_DIR

    checkpoint = checkpoint.resolve()
    if checkpoint.is_relative_to(LOGS_DIR.resolve()):
        return checkpoint.parent / what
    return new_run_dir(LOGS_DIR / task / what)


def config_to_jsonable(obj: object) -> object:
    """Dataclass configs (with term functions) as plain JSON data."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: config_to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {str(k): config_to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [config_to_jsonable(v) for v in obj]
    if isinstance(obj, enum.Enum):
        return obj.name
    if callable(obj):
        return f"{obj.__module__}.{obj.__qualname__}"
    return obj


def run_config(run_dir: Path) -> dict:
    """A run folder's config.json as written by dump_config; {} where it has none or it does not read."""
    try:
        config = json.loads((run_dir / "config.json").read_text())
    except (OSError, ValueError):
        return {}
    return config if isinstance(config, dict) else {}


def training_record(checkpoint: Path) -> dict | None:
    """How a run's checkpoint was trained, from the config.json beside it, for the policy file's metadata: the run,
    its seed, the checkpoint it went on from and its sensor-delay randomisation (None where it trained undelayed);
    None where the checkpoint has no run folder."""
    config = run_config(checkpoint.parent)
    if not config:
        return None
    delay = config.get("env", {}).get("delay") or {}
    start = config.get("start") or {}
    went_on_from = start.get("resume") or start.get("actor_checkpoint")
    return {
        "run": checkpoint.parent.name,
        "checkpoint": checkpoint.name,
        "seed": config.get("train", {}).get("seed"),
        "went_on_from": f"{Path(went_on_from).parent.name}/{Path(went_on_from).name}" if went_on_from else None,
        "delay": delay if delay.get("steps") or delay.get("max_steps") else None,
    }


def policy_training(path: str | Path) -> dict | None:
    """How a policy file (export --actor_out: its metadata) or a run's checkpoint (its run's config.json) was
    trained; None where neither says."""
    infos = load_tensors(path, "cpu").get("infos") or {}
    return infos.get("training") or training_record(Path(path))


def dump_config(run_dir: Path, **configs: object) -> None:
    """Write every config of the run to run_dir/config.json."""
    data = {name: config_to_jsonable(cfg) for name, cfg in configs.items()}
    (run_dir / "config.json").write_text(json.dumps(data, indent=2))
