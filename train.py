"""Train a hiercpg task with rsl_rl's PPO: python train.py --task a1_spinal [--num_envs N ...]."""

from __future__ import annotations

import time

LAUNCHED = time.time()  # before the heavy imports: the cold-start figure counts them

import argparse  # noqa: E402
import contextlib  # noqa: E402
import dataclasses  # noqa: E402
import json  # noqa: E402
import signal  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import TYPE_CHECKING  # noqa: E402

from hiercpg import LOGS_DIR, overrides  # noqa: E402
from hiercpg.cli import (  # noqa: E402
    ArgumentParser,
    UsageError,
    add_config_overrides,
    add_legged_gym_args,
    config_overrides,
    nonnegative_float,
    one_line_errors,
    positive_int,
)
from hiercpg.envs.delays import SENSOR_GROUPS, TRAINING_DELAY_GROUPS, randomised_delay  # noqa: E402
from hiercpg.rl.checkpoints import (  # noqa: E402
    check_compatible,
    check_contract,
    checkpoint_from_flags,
    critic_state,
    curriculum_state,
    load_safe,
    widen_actor,
    widen_inputs,
)

if TYPE_CHECKING:
    from hiercpg.envs.config import EnvCfg
    from hiercpg.rl.config import PpoCfg
    from hiercpg.tasks import Task

FRESH_CRITIC_WARMUP = 50
"""Updates a trained actor (--actor_checkpoint) is held for while a fresh critic learns its first values."""
FIRST_UPDATES_HELD = 2
"""Updates a trained actor is held for when it starts a new run with a trained critic: the optimiser is new either
way, and Adam's first step moves every weight by the full learning rate (a KL of ~1 on a trained actor at the
config's 1e-3); its moments and the KL-adaptive rate settle on the discarded
steps (two suffice: the probe's first kept update then stays at the schedule's KL, ~0.03)."""


def main(argv: list[str] | None = None) -> Path | None:
    """Parse flags, build the env and runner, train; returns the run folder (None on ranks > 0)."""
    parser = ArgumentParser(prog="train.py", description=__doc__)
    add_legged_gym_args(parser)
    parser.add_argument(
        "--spinal_checkpoint", help="a1_descending: the frozen spinal actor (default: the committed one)"
    )
    parser.add_argument(
        "--randomize_delay_ms",
        type=int,
        help="train with sensor delays: every episode delays IMU, joints and height map by 0..this many ms",
    )
    parser.add_argument(
        "--randomize_delay_policy",
        choices=("both", "spinal", "descending"),
        default="both",
        help="whose inputs --randomize_delay_ms delays (descending: phase 2's frozen spinal policy sees no delay)",
    )
    parser.add_argument(
        "--randomize_delay_groups",
        nargs="+",
        choices=SENSOR_GROUPS,
        default=list(TRAINING_DELAY_GROUPS),
        help=f"which sensors --randomize_delay_ms delays (default: {' '.join(TRAINING_DELAY_GROUPS)})",
    )
    parser.add_argument(
        "--randomize_delay_undelayed_share",
        type=float,
        default=0.0,
        help="with --randomize_delay_ms: the share of episodes with no delay at all (0 <= share < 1; default 0)",
    )
    parser.add_argument(
        "--actor_checkpoint",
        help="start a new run's actor from this exported actor or model_<N>.pt of the same task",
    )
    parser.add_argument(
        "--critic_warmup",
        type=int,
        help=f"iterations in which only the critic learns (with --actor_checkpoint: {FRESH_CRITIC_WARMUP} by default, "
        f"{FIRST_UPDATES_HELD} if --critic_checkpoint is given too; else 0)",
    )
    parser.add_argument(
        "--critic_checkpoint",
        help="start the critic from this model_<N>.pt of another run (e.g. a1_joint from its phase-2 run)",
    )
    parser.add_argument(
        "--widen_obs",
        action="store_true",
        help="with --actor_checkpoint/--critic_checkpoint of a policy with fewer observations (the task appends "
        "terms): the new inputs start with zero weights, so the policy acts as the one loaded",
    )
    parser.add_argument(
        "--curriculum_checkpoint",
        help="start a new run's terrain curriculum from the levels in this model_<N>.pt or export --critic_out file",
    )
    parser.add_argument(
        "--compile_env_step",
        metavar="{off,cuda,always}",
        help="torch.compile the env's torch blocks (SimulationCfg.compile_env_step; default: the task's)",
    )
    parser.add_argument(
        "--capture_env_step",
        choices=("on", "off"),
        help="replay the env's torch blocks as CUDA graphs (SimulationCfg.capture_env_step; default: the task's)",
    )
    add_config_overrides(parser)
    parser.add_argument(
        "--ppo",
        metavar="CLASS",
        help="the PPO class, e.g. PPO (rsl_rl's own) or hiercpg.rl.ppo:SyncFreePPO (default: the task's)",
    )
    parser.add_argument(
        "--entropy_coef",
        type=nonnegative_float,
        help="PPO's entropy bonus (PpoCfg.entropy_coef; default: the task's, 0.01); repeat it when resuming",
    )
    parser.add_argument("--distributed", action="store_true", help="multi-GPU under torchrun (one rank per GPU)")
    parser.add_argument("--video", action="store_true", help="record clips of 4 robots into <run>/videos/")
    parser.add_argument("--video_interval", type=positive_int, default=100, help="iterations between clips")
    parser.add_argument("--video_length", type=positive_int, default=200, help="policy steps per clip")
    parser.add_argument("--log_root", default=str(LOGS_DIR), help="folder that holds <experiment>/<run>/")
    args = parser.parse_args(argv)
    started = LAUNCHED
    with one_line_errors():
        return _train(args, started)


def _train(args: argparse.Namespace, started: float) -> Path | None:
    import torch

    from hiercpg.rl.distributed import configure_nccl, rank_setup
    from hiercpg.rl.runner import Runner, dump_config, new_run_dir, run_name_of
    from hiercpg.rl.stages import check_stages, follow_stages
    from hiercpg.sim import resolve_device
    from hiercpg.tasks import get_task

    task = get_task(args.task)
    if args.video:
        from hiercpg.video import require_video_support

        require_video_support()
    items = overrides.split(config_overrides(args), ["env", "train"])
    env_cfg, train_cfg = task.make_env_cfg(), overrides.apply(task.make_train_cfg(), items["train"])
    warmup = _critic_warmup_from_flags(args)  # contradicting start flags before any file is looked up
    experiment_name = args.experiment_name or train_cfg.experiment_name
    log_root = Path(args.log_root) / experiment_name
    resume_path = checkpoint_from_flags(log_root, args.load_run, args.checkpoint) if args.resume else None
    resumed = load_safe(resume_path) if resume_path is not None else None
    seed = args.seed if args.seed is not None else _resumed_seed(resume_path)
    seed = train_cfg.seed if seed is None else seed
    rank = rank_setup(args.distributed, args.device, seed)
    if args.distributed:
        configure_nccl()
    device = resolve_device(rank.device or args.device)
    on_cpu = device == "cpu"
    num_envs = args.num_envs or (train_cfg.cpu_num_envs if on_cpu else env_cfg.num_envs)
    recipe_iterations = train_cfg.cpu_max_iterations if on_cpu else train_cfg.max_iterations
    max_iterations = args.max_iterations or _rest_of_recipe(recipe_iterations, resumed)
    env_cfg = _env_cfg_from_flags(args, dataclasses.replace(env_cfg, num_envs=num_envs), task, items["env"])
    train_cfg = dataclasses.replace(
        train_cfg,
        algorithm=_algorithm_from_flags(args, train_cfg.algorithm),
        seed=rank.seed,
        max_iterations=max_iterations,
        experiment_name=experiment_name,
    )
    check_stages(train_cfg, env_cfg)

    torch.manual_seed(rank.seed)
    why = "no GPU found" if on_cpu and args.device is None else "requested" if args.device else "GPU found"
    ranks = f" rank={rank.rank}/{rank.world_size}" if rank.world_size > 1 else ""
    print(
        f"hiercpg: task={task.name} device={device} ({why}) num_envs={num_envs} "
        f"max_iterations={max_iterations} seed={rank.seed}{ranks}",
        flush=True,
    )
    env = task.make_env(env_cfg, device)
    if resumed is not None:  # validate before anything is written
        check_compatible(resumed, resume_path, task.name, env.num_obs, env.num_actions)
    critic = critic_state(args.critic_checkpoint) if args.critic_checkpoint else None  # checked before writing
    if critic is not None and args.widen_obs:
        critic = widen_inputs(critic, env.num_obs, args.critic_checkpoint)
    curriculum = curriculum_state(args.curriculum_checkpoint) if args.curriculum_checkpoint else None
    if curriculum is not None and not env.training_state():
        raise UsageError(f"task '{task.name}' has no terrain curriculum for --curriculum_checkpoint")
    actor = None
    if args.actor_checkpoint:  # checked before writing
        actor = load_safe(args.actor_checkpoint, map_location=device)
        if args.widen_obs:
            actor = widen_actor(actor, env.num_obs, args.actor_checkpoint)
        check_compatible(actor, args.actor_checkpoint, task.name, env.num_obs, env.num_actions)
        check_contract(actor, args.actor_checkpoint, env.policy_contract())
    # A resumed run keeps the name of the run it goes on from, so scripts that look for it by name find it.
    run_name = args.run_name or (run_name_of(resume_path.parent) if resume_path is not None else "")
    run_dir = new_run_dir(log_root, run_name) if rank.is_main else None  # only rank 0 writes
    if run_dir is not None:
        start = {
            "resume": str(resume_path) if resume_path else None,
            "actor_checkpoint": args.actor_checkpoint,
            "critic_checkpoint": args.critic_checkpoint,
            "widen_obs": args.widen_obs,
            "critic_warmup": warmup,
        }
        configs = {"task": task.name, "env": env_cfg, "train": train_cfg, "device": device, "start": start}
        dump_config(run_dir, world_size=rank.world_size, **configs)
        if args.video:
            from hiercpg.video import EnvRecorder

            every = args.video_interval * train_cfg.num_steps_per_env
            env.recorder = EnvRecorder(
                env, run_dir / "videos", every_steps=every, length_steps=args.video_length, name="train"
            )
    runner = Runner(
        env,
        train_cfg.to_rsl_rl(),
        task.name,
        str(run_dir) if run_dir else None,
        device,
        launch_time=started if rank.is_main else None,
    )
    if resume_path is not None:
        runner.load(str(resume_path))
        print(f"hiercpg: resumed from {resume_path} at iteration {runner.current_learning_iteration}", flush=True)
    elif critic is not None:
        runner.load_critic(critic, args.critic_checkpoint)
        print(f"hiercpg: critic started from {args.critic_checkpoint}", flush=True)
    if actor is not None:
        runner.load_actor(actor["actor_state_dict"], args.actor_checkpoint)
        print(f"hiercpg: actor started from {args.actor_checkpoint}", flush=True)
    if curriculum is not None:
        env.load_training_state(curriculum)
        levels = env.training_state()["terrain_levels"].float().mean().item()
        print(f"hiercpg: curriculum levels from {args.curriculum_checkpoint} (mean row {levels:.2f})", flush=True)
    if warmup:
        runner.hold_actor(warmup)
        print(f"hiercpg: only the critic learns in the first {warmup} iterations", flush=True)
    follow_stages(runner, train_cfg, env_cfg)
    if run_dir is not None:
        print(
            f"hiercpg: logging to {run_dir} ({time.time() - started:.1f} s after launch, "
            f"graph={'on' if env.sim.uses_graph else 'off'})",
            flush=True,
        )
    learn_started = time.time()
    try:
        with _interrupt_on_sigterm():
            runner.learn(num_learning_iterations=max_iterations, init_at_random_ep_len=True)
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM (a scheduler's time limit): keep what was learned
        if run_dir is None:
            raise
        path = run_dir / f"model_{runner.current_learning_iteration}.pt"
        runner.save(str(path))
        print(f"hiercpg: interrupted; saved {path} (resume with --resume --load_run {run_dir.name})", flush=True)
    if run_dir is not None:
        _print_summary(runner, env, task.name, run_dir, time.time() - learn_started)
    if env.recorder is not None:
        env.recorder.close()
    return run_dir


def _env_cfg_from_flags(args: argparse.Namespace, env_cfg: EnvCfg, task: Task, items: list[str]) -> EnvCfg:
    """The task's env config with what the flags (spinal actor, env step, sensor delays) and the env's
    override items change."""
    if args.spinal_checkpoint and not task.hierarchical:
        raise UsageError(f"--spinal_checkpoint applies to hierarchical tasks, not to task '{task.name}'")
    flags = {
        "spinal_checkpoint": args.spinal_checkpoint,
        "sim.compile_env_step": args.compile_env_step,
        "sim.capture_env_step": None if args.capture_env_step is None else args.capture_env_step == "on",
    }
    flag_items = [f"{field}={json.dumps(value)}" for field, value in flags.items() if value is not None]
    env_cfg = overrides.apply(env_cfg, flag_items + items)
    if args.randomize_delay_undelayed_share and args.randomize_delay_ms is None:
        raise UsageError("--randomize_delay_undelayed_share applies with --randomize_delay_ms")
    if args.randomize_delay_ms is not None:
        policy_dt = env_cfg.physics_dt * env_cfg.decimation
        delay = randomised_delay(
            args.randomize_delay_ms,
            policy_dt,
            args.randomize_delay_policy,
            tuple(args.randomize_delay_groups),
            args.randomize_delay_undelayed_share,
        )
        env_cfg = dataclasses.replace(env_cfg, delay=delay)
    return env_cfg


def _algorithm_from_flags(args: argparse.Namespace, algorithm: PpoCfg) -> PpoCfg:
    """The task's PPO settings with what the flags change (the PPO class, the entropy bonus)."""
    from hiercpg.rl.ppo import check_ppo_class

    if args.ppo is not None:
        check_ppo_class(args.ppo)
    flags = {"class_name": args.ppo, "entropy_coef": args.entropy_coef}
    return overrides.apply(algorithm, [f"{k}={json.dumps(v)}" for k, v in flags.items() if v is not None])


def _rest_of_recipe(recipe_iterations: int, resumed: dict | None) -> int:
    """Iterations to run without --max_iterations: the recipe's, or on --resume those left of it (a run stopped
    by a time limit and resumed ends where one uninterrupted launch would, in the same stages)."""
    if resumed is None:
        return recipe_iterations
    start = int(resumed.get("iter", -1)) + 1
    if start >= recipe_iterations:
        raise UsageError(
            f"the resumed run is at iteration {start}, past the recipe's {recipe_iterations}; "
            f"--max_iterations N trains N more"
        )
    return recipe_iterations - start


def _resumed_seed(resume_path: Path | None) -> int | None:
    """The seed of the run a checkpoint comes from (its config.json beside it), which a resumed run keeps unless
    --seed is given; None where there is no such file."""
    from hiercpg.rl.runner import training_record

    if resume_path is None:
        return None
    with contextlib.suppress(ValueError, TypeError, AttributeError):  # no run folder, or a config of another shape
        return int(training_record(resume_path)["seed"])
    return None


def _critic_warmup_from_flags(args: argparse.Namespace) -> int:
    """Iterations in which only the critic learns; refuses start flags that contradict each other."""
    if args.critic_checkpoint and args.resume:
        raise UsageError("--critic_checkpoint starts a new run; a resumed run brings its own critic")
    if args.actor_checkpoint and args.resume:
        raise UsageError("--actor_checkpoint starts a new run; a resumed run brings its own actor")
    if args.curriculum_checkpoint and args.resume:
        raise UsageError("--curriculum_checkpoint starts a new run; a resumed run brings its own curriculum")
    if args.widen_obs and not (args.actor_checkpoint or args.critic_checkpoint):
        raise UsageError("--widen_obs applies to --actor_checkpoint and --critic_checkpoint")
    if args.critic_warmup is not None and args.critic_warmup < 0:
        raise UsageError(f"--critic_warmup must be 0 or more (got {args.critic_warmup})")
    if args.critic_warmup is not None:
        return args.critic_warmup
    if not args.actor_checkpoint:
        return 0
    return FIRST_UPDATES_HELD if args.critic_checkpoint else FRESH_CRITIC_WARMUP


def _print_summary(runner, env, task: str, run_dir: Path, seconds: float) -> None:
    """What the run produced, and how to watch it."""
    import statistics

    models = sorted(run_dir.glob("model_*.pt"), key=lambda p: int(p.stem.split("_")[1]))
    print(f"hiercpg: trained to iteration {runner.current_learning_iteration} in {seconds / 60:.1f} min", flush=True)
    if models:
        print(f"hiercpg: final checkpoint {models[-1]}", flush=True)
    rewards, lengths = runner.logger.rewbuffer, runner.logger.lenbuffer
    if rewards:
        ended, fell = env.episode_counts.tolist()
        falls = (
            f"; over the whole run, {100 * fell / ended:.0f} % of {ended:.0f} episodes ended in a fall" if ended else ""
        )
        length = statistics.mean(lengths)
        print(
            f"hiercpg: last {len(rewards)} episodes: mean reward {statistics.mean(rewards):.2f}, "
            f"mean episode length {length:.0f} steps ({length * env.dt:.1f} s){falls}",
            flush=True,
        )
    for name, counts in env.terrain.level_histogram().items():
        total = sum(counts)
        mean = sum(level * n for level, n in enumerate(counts)) / total
        top3 = sum(counts[-3:]) / total
        print(f"hiercpg: curriculum {name}: envs per level {counts}, mean level {mean:.2f}, top 3 rows {top3:.0%}")
    print(f"hiercpg: watch it: python play.py --task {task} --load_run {run_dir.name} [--video]", flush=True)


@contextlib.contextmanager
def _interrupt_on_sigterm():
    """Turn SIGTERM into KeyboardInterrupt while training, so `timeout` or a scheduler ends it like Ctrl-C."""

    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    main()
