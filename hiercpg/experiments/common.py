"""Shared pieces of the experiments: the hierarchical env at a fixed command, policies, foot traces."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import torch

from hiercpg import committed_policy
from hiercpg.cli import ArgumentParser, add_config_overrides, config_overrides, one_line_errors
from hiercpg.cpg import LEG_NAMES
from hiercpg.envs.config import FALL_CAUSES, InitStateCfg
from hiercpg.envs.descending_env import DescendingEnv, DescendingEnvCfg
from hiercpg.eval import eval_env_cfg, task_policy
from hiercpg.rl.policy import act
from hiercpg.tasks import Task
from hiercpg.terrain import CurriculumTerrainCfg

DEFAULT_TASK = "a1_descending"
"""The hierarchical task whose committed policy is the best one today (docs/experiments.md)."""


def experiment_parser(prog: str, description: str | None) -> ArgumentParser:
    """The flags every experiment takes: the descending policy, its spinal actor, device, --json, --out."""
    parser = ArgumentParser(prog=prog, description=description)
    parser.add_argument(
        "--task", default=DEFAULT_TASK, help=f"the hierarchical task of the policy (default: {DEFAULT_TASK})"
    )
    parser.add_argument(
        "--checkpoint",
        help="the descending policy, checkpoint or actor file (default: the task's committed one)",
    )
    parser.add_argument("--spinal_checkpoint", help="the spinal actor it was trained with (default: committed)")
    parser.add_argument("--device", default=None, help="cpu, cuda or cuda:N (default: cuda if present)")
    parser.add_argument("--json", action="store_true", help="one JSON object per row")
    parser.add_argument("--seed", type=int, default=0, help="seed of the start positions and terrain draws")
    add_config_overrides(parser)
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="folder for CSVs and figures (default: a new logs/experiments/<experiment>/<date>_<time>/)",
    )
    return parser


@dataclasses.dataclass(frozen=True)
class PolicySource:
    """The hierarchy an experiment runs: a registered task, its env config (buffers as asked), the
    descending policy file and the spinal actor it was trained with (None: the config's)."""

    task: Task
    env_cfg: DescendingEnvCfg
    checkpoint: str
    spinal_checkpoint: str | None = None


def parse_experiment_args(parser: ArgumentParser, argv: list[str] | None, experiment: str, check=None):
    """Parse, resolve the device, run the experiment's own input check (check(args), if given), seed torch, and
    only then pick the output folder, so that bad input leaves no empty one behind: --out, else a fresh run
    folder under logs/ (the committed results in docs/ are only rewritten when --out names them). args.policy
    is the PolicySource; args.device the resolved device."""
    from hiercpg import LOGS_DIR
    from hiercpg.rl.runner import new_run_dir
    from hiercpg.sim import resolve_device

    args = parser.parse_args(argv)
    args.policy = policy_source(args, args.task, args.checkpoint, args.spinal_checkpoint)
    with one_line_errors():
        args.device = resolve_device(args.device)
        if check is not None:
            check(args)
    torch.manual_seed(args.seed)
    args.out = args.out if args.out is not None else new_run_dir(LOGS_DIR / "experiments" / experiment)
    args.experiment = experiment
    spinal = args.policy.spinal_checkpoint or args.policy.env_cfg.spinal_checkpoint
    print(
        f"hiercpg: {experiment}: task={args.policy.task.name} policy={args.policy.checkpoint} spinal={spinal} "
        f"seed={args.seed} out={args.out}",
        file=sys.stderr,
        flush=True,
    )
    return args


def write_run_record(args) -> None:
    """config.json in the output folder, beside the CSVs: the task, policy files, flags and env config that ran."""
    import json

    from hiercpg import ROOT_DIR
    from hiercpg.rl.runner import config_to_jsonable, policy_training

    root = f"{ROOT_DIR}/"

    def portable(value: object) -> object:  # paths inside the repository relative to its root
        return str(value).replace(root, "") if isinstance(value, str | Path) else value

    source = args.policy
    flags = {k: portable(v) for k, v in vars(args).items() if k != "policy"}
    env = json.loads(json.dumps(config_to_jsonable(source.env_cfg)).replace(root, ""))
    record = {
        "experiment": args.experiment,
        "task": source.task.name,
        "policy": portable(source.checkpoint),
        "spinal_policy": portable(source.spinal_checkpoint or source.env_cfg.spinal_checkpoint),
        "policy_training": policy_training(source.checkpoint),
        "flags": flags,
        "env": env,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "config.json").write_text(json.dumps(record, indent=2))


def policy_source(args, task_name: str, checkpoint: str | None, spinal_checkpoint: str | None) -> PolicySource:
    """A PolicySource of a registered hierarchical task (its committed policy unless a checkpoint is named),
    with the config overrides of args (every hierarchy an experiment runs); a one-line exit on bad input."""
    from hiercpg import overrides
    from hiercpg.tasks import get_task

    with one_line_errors():
        task = get_task(task_name)
        if not task.hierarchical:
            raise ValueError(f"task '{task_name}' is not a hierarchical (descending) task")
        env_cfg = overrides.apply(task.make_env_cfg(), overrides.split(config_overrides(args), ["env"])["env"])
    return PolicySource(task, env_cfg, checkpoint or str(committed_policy(task.name)), spinal_checkpoint)


def add_compare_args(parser: ArgumentParser, what: str) -> None:
    """--compare CHECKPOINT [--compare_task] [--compare_spinal_checkpoint]: a second hierarchy run through the
    same experiment (what: what the comparison adds, for the help)."""
    parser.add_argument("--compare", metavar="CHECKPOINT", help=f"a second descending policy; {what}")
    parser.add_argument("--compare_task", help="the second policy's task (default: --task)")
    parser.add_argument("--compare_spinal_checkpoint", help="the second policy's spinal actor (default: committed)")


def policy_sources(args) -> dict[str, PolicySource]:
    """{"policy": args.policy} and, with --compare, {"compare": the second hierarchy}."""
    from hiercpg.cli import fail

    if (args.compare_task or args.compare_spinal_checkpoint) and not args.compare:
        fail("--compare_task and --compare_spinal_checkpoint need --compare CHECKPOINT")
    sources = {"policy": args.policy}
    if args.compare:
        task = args.compare_task or args.task
        sources["compare"] = policy_source(args, task, args.compare, args.compare_spinal_checkpoint)
    return sources


def course_env_cfg(columns: np.ndarray, base: DescendingEnvCfg) -> DescendingEnvCfg:
    """The descending env of a task's config (base) on one fixed course for every env."""
    return dataclasses.replace(base, terrain=CurriculumTerrainCfg.on_course(columns))


@dataclasses.dataclass
class CourseWalk:
    """What walk_course saw of each robot (N,): the first fall cause that fired, where and when, whether or not
    it ended the episode (the env's TerminationCfg.ends_episode says which do)."""

    reached: torch.Tensor
    """The trunk passed the course's end before the episode ended."""
    fell: torch.Tensor
    """A fall ended the episode before the end was reached."""
    first_causes: torch.Tensor
    """(N, 3) bool: the fall causes (FALL_CAUSES) of the first step at which any fired; all False if none did."""
    first_x: torch.Tensor
    """Trunk x at that step [m] (NaN if none fired)."""
    first_t: torch.Tensor
    """Time of that step [s] (NaN if none fired)."""
    furthest_x: torch.Tensor
    """Furthest trunk x before the episode ended or the end was reached [m]."""
    speed: torch.Tensor
    """Mean forward speed from the start to the course's end [m/s] (NaN if the end was not reached): a success
    counts at the commanded speed only if it was walked near it."""

    def success(self, causes: tuple[str, ...] = FALL_CAUSES) -> torch.Tensor:
        """Reached the end with none of these causes ever firing on the way (FALL_CAUSES: the full rule)."""
        columns = [FALL_CAUSES.index(c) for c in causes]
        return self.reached & ~self.fell & ~self.first_causes[:, columns].any(dim=1)


def walk_course(env: DescendingEnv, policy, duration: float, course_end: float, after_step=None) -> CourseWalk:
    """Run the policy until every robot reached the course end or fell (or duration ran out).

    A robot counts once, by what happened first. after_step(step, reached, fell) is called after every step
    (traces, frequency logs).
    """
    n, device = env.num_envs, env.device
    fell = torch.zeros(n, dtype=torch.bool, device=device)
    reached = torch.zeros_like(fell)
    first_causes = torch.zeros(n, len(FALL_CAUSES), dtype=torch.bool, device=device)
    first_x = torch.full((n,), torch.nan, device=device)
    first_t = torch.full_like(first_x, torch.nan)
    furthest = env.state.base_pos_w[:, 0].clone()
    start_x = furthest.clone()
    speed = torch.full_like(first_x, torch.nan)
    obs = env.get_observations()
    for step in range(round(duration / env.dt)):
        x_before = env.state.base_pos_w[:, 0].clone()  # a robot whose episode ends is reset within the step
        obs, _, dones, extras = env.step(act(policy, obs))
        finished = fell | reached
        x_now = torch.where(dones, x_before, env.state.base_pos_w[:, 0])
        first = extras["fall_causes"].any(dim=1) & ~first_causes.any(dim=1) & ~finished
        first_causes |= extras["fall_causes"] & first.unsqueeze(1)
        first_x = torch.where(first, x_now, first_x)
        first_t = torch.where(first, (step + 1) * env.dt, first_t)
        furthest = torch.where(finished, furthest, torch.maximum(furthest, x_now))
        fell |= dones & ~extras["time_outs"] & ~reached
        x_after = env.state.base_pos_w[:, 0]
        arrived = (x_after > course_end - 0.3) & ~fell & ~reached
        speed = torch.where(arrived, (x_after - start_x) / ((step + 1) * env.dt), speed)
        reached |= arrived
        if after_step is not None:
            after_step(step, reached, fell)
        if bool((fell | reached).all()):
            break
    return CourseWalk(reached, fell, first_causes, first_x, first_t, furthest, speed)


def source_env(
    source: PolicySource, cfg: DescendingEnvCfg, num_envs: int, vx: float, duration: float, device: str
) -> DescendingEnv:
    """The source's task env on cfg (the source's env_cfg, e.g. put on a course) at a fixed forward command,
    without observation noise, with longer episodes than training and the source's spinal actor."""
    cfg = dataclasses.replace(
        eval_env_cfg(cfg, num_envs, vx, duration),
        init_state=InitStateCfg(
            xy_range=0.2, roll_pitch_range=0.0, joint_pos_range=0.05, base_lin_vel_range=0.0, base_ang_vel_range=0.0
        ),
        **({"spinal_checkpoint": source.spinal_checkpoint} if source.spinal_checkpoint else {}),
    )
    return source.task.make_env(cfg, device)


def descending_policy(env: DescendingEnv, source: PolicySource, device: str):
    """The source's trained descending actor (checked against its task), reading the env's 'policy' group."""
    return task_policy(source.task, env, source.checkpoint, device)


class FootTrace:
    """Per step, for one env and some legs: the spinal foot target (offsets zero), the offsets, the executed foot.

    All in the hip frame of each leg (x forward, z up) [m], as in the paper's Fig. 3 and Fig. 4.
    """

    def __init__(self, env: DescendingEnv, env_index: int, legs: tuple[str, ...]) -> None:
        self.env, self.index = env, env_index
        self.legs = [LEG_NAMES.index(leg) for leg in legs]
        self.names = legs
        model = env.sim.mj_model
        self.trunk = model.body("trunk").id
        self.hips = [model.body(f"{leg}_hip").id for leg in legs]
        self.feet = [model.site(f"{leg}_foot").id for leg in legs]
        self.rows: list[dict[str, float]] = []

    def record(self, time: float) -> None:
        env, i = self.env, self.index
        cpg = env.cpg
        saved = cpg.x_off[i].clone(), cpg.z_off[i].clone()
        cpg.x_off[i], cpg.z_off[i] = 0.0, 0.0
        spinal = cpg.foot_targets()[i]
        cpg.x_off[i], cpg.z_off[i] = saved
        rotation = env.sim.xmat[i, self.trunk]
        row = {"t": time, "base_x": env.state.base_pos_w[i, 0].item(), "vx": env.state.base_lin_vel_b[i, 0].item()}
        for name, leg, hip, foot in zip(self.names, self.legs, self.hips, self.feet, strict=True):
            executed = rotation.T @ (env.sim.site_xpos[i, foot] - env.sim.xpos[i, hip])
            row |= {
                f"{name}_x_spinal": spinal[leg, 0].item(),
                f"{name}_z_spinal": spinal[leg, 2].item(),
                f"{name}_x_desc": cpg.x_off[i, leg].item(),
                f"{name}_z_desc": cpg.z_off[i, leg].item(),
                f"{name}_x_exec": executed[0].item(),
                f"{name}_z_exec": executed[2].item(),
            }
        self.rows.append(row)


def write_csv(path: Path, rows: list[dict]) -> None:
    """Rows of equal keys as CSV."""
    import csv

    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {path}", file=sys.stderr, flush=True)  # stderr: stdout stays one JSON object per row


def save_figure(fig, path: Path) -> None:
    """Write a matplotlib figure and say where."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"wrote {path}", file=sys.stderr, flush=True)
