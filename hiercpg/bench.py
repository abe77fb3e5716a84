"""Throughput benchmark: raw MuJoCo Warp vs our env vs end-to-end PPO, in one process on one device.

    python -m hiercpg.bench [--task a1_spinal] [--num_envs 4096 16384] [--variants eager captured compiled]
                            [--device cuda] [--json] [--cold_start] [--inductor KEY=VALUE ...]

Rows, for each num_envs (same compiled robot model, same device):
  raw_flat     mujoco_warp.step of the robot on flat ground (the task's robot and physics dt) with the
               motors replaced by position servos holding the nominal stance (Kp, Kd of the task): the
               engine's own cost for this robot, standing, with its sensors at every step (mujoco_warp.step
               as it comes; the env evaluates them on the last substep only). Every ratio_to_raw divides
               by this row.
  raw_terrain  the same on the task's terrain (curriculum tasks only): what the terrain costs the engine.
  physics      the env's own physics graph alone (CPG + IK + PD kernel + mujoco_warp.step, decimation x),
               from the standing start.
  physics_in_env  the device time of that graph inside the env row's steps (random actions: falls, resets,
               more solver iterations): the engine's cost under the env's load; ratio_to_physics_in_env of
               the env row is then the share the torch work around it leaves.
  env          our env.step with random actions (CPG + IK + PD kernel, observations, rewards, resets),
               once per variant: eager torch, "captured" (the torch blocks replayed as CUDA graphs),
               "compiled" (torch.compile'd blocks, then captured).
  train        PPO iterations (rollout + update), counted in policy steps, with the collection and
               learning seconds per iteration; one row per --ppo class (ours, whose update reads the GPU
               once, and rsl_rl's).
  cold         (with --cold_start) seconds from launching train.py to its first finished iteration with
               empty kernel caches (warp's and torch.compile's)
Physics steps/s = policy steps/s x decimation.
"""

from __future__ import annotations

import ast
import contextlib
import copy
import dataclasses
import gc
import json
import os
import re
import subprocess
import sys
import tempfile
import time

import mujoco
import torch
import torch._inductor.config as inductor_config

from hiercpg import ROOT_DIR, overrides
from hiercpg.cli import ArgumentParser, add_config_overrides, config_overrides, fail, first_line, positive_int
from hiercpg.log import warn

VARIANTS = {"eager": (False, False), "captured": (True, False), "compiled": (True, True)}
"""Env step variants: (replay the torch blocks as CUDA graphs, torch.compile them first)."""


def _sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def _servo_model(mj_model: mujoco.MjModel, kp: float, kd: float, torque_limit: float) -> mujoco.MjModel:
    """Copy of the model whose motors are position servos (what a raw MJWarp benchmark of a robot uses)."""
    model = copy.deepcopy(mj_model)
    model.actuator_gaintype[:] = mujoco.mjtGain.mjGAIN_FIXED
    model.actuator_biastype[:] = mujoco.mjtBias.mjBIAS_AFFINE
    model.actuator_gainprm[:, 0] = kp
    model.actuator_biasprm[:, :3] = [0.0, -kp, -kd]
    model.actuator_ctrllimited[:] = 0
    model.actuator_forcelimited[:] = 1
    model.actuator_forcerange[:] = [-torque_limit, torque_limit]
    return model


def bench_raw(env, steps: int, on_terrain: bool = False) -> dict:
    """Replay graphs of `decimation` raw mujoco_warp steps on the servo copy of env's model (flat ground, or
    the env's own terrain)."""
    from hiercpg.envs.robot import build_model
    from hiercpg.sim import Simulation
    from hiercpg.terrain import FlatTerrainCfg

    cfg = env.cfg
    terrain = env.terrain if on_terrain else FlatTerrainCfg().make(env.num_envs, env.device)
    model = _servo_model(build_model(cfg, terrain), cfg.pd.kp, cfg.pd.kd, cfg.pd.torque_limit)
    sim = Simulation(model, env.num_envs, env.device, dataclasses.replace(cfg.sim, sensors_every_substep=True))
    if on_terrain:  # the robots where the env put them, on the boxes of their courses (they stand still)
        env.terrain.place_boxes(env.sim.qpos[:, 0:3])
        sim.qpos[:] = env.sim.qpos
        sim.geom_xpos[:] = env.sim.geom_xpos
        env_views = env.sim.per_world_model_fields(env.terrain.per_world_model_fields)  # the boxes' lengths
        for name, view in sim.per_world_model_fields(tuple(env_views)).items():
            view[:] = env_views[name]
    else:
        sim.qpos[:, 2] = cfg.init_state.base_height
        sim.qpos[:, 7:] = env.default_joint_pos
    sim.ctrl[:] = env.default_joint_pos
    sim.set_substeps(lambda: None, cfg.decimation)
    seconds = _time_steps(sim.step, steps, env.device)
    name = "raw_terrain" if on_terrain else "raw_flat"
    return _row(name, env, steps * env.num_envs / seconds, graph=sim.uses_graph, **_physics_load(sim))


def bench_physics(env, steps: int) -> dict:
    """The env's physics graph alone (no torch work around it), from the env's current state."""
    seconds = _time_steps(env.sim.step, steps, env.device)
    return _row("physics", env, steps * env.num_envs / seconds, graph=env.sim.uses_graph, **_physics_load(env.sim))


def _time_steps(step, steps: int, device: str) -> float:
    for _ in range(20):
        step()
    _sync(device)
    start = time.perf_counter()
    for _ in range(steps):
        step()
    _sync(device)
    return time.perf_counter() - start


def _random_action_step(env):
    """One env.step with fresh uniform random actions: the load of both the env and the physics_in_env row."""
    actions = torch.empty(env.num_envs, env.num_actions, device=env.device)
    return lambda: env.step(actions.uniform_(-4.0, 4.0))


def bench_env(env, steps: int) -> dict:
    """env.step with uniform random actions."""
    seconds = _time_steps(_random_action_step(env), steps, env.device)
    return _row("env", env, steps * env.num_envs / seconds, graph=env.sim.uses_graph, **_physics_load(env.sim))


def bench_physics_in_env(env, steps: int) -> dict:
    """Device time of the env's physics graph inside env.step with random actions: the engine's cost under
    the load the env makes (falls, resets, flailing legs need more solver iterations than standing robots)."""
    on_gpu = env.device.startswith("cuda")
    spans = []
    env.sim.time_steps(spans)
    try:
        _time_steps(_random_action_step(env), steps, env.device)
    finally:
        env.sim.time_steps(None)
    timed = spans[-steps:]
    seconds = sum(b.elapsed_time(e) / 1e3 for b, e in timed) if on_gpu else sum(timed)
    return _row("physics_in_env", env, steps * env.num_envs / seconds, graph=env.sim.uses_graph)


def _physics_load(sim) -> dict:
    """What the engine's cost depends on, in the state the timed steps left."""
    return {
        "contacts": round(sim.contacts_per_world(), 3),
        "broadphase_pairs": round(sim.broadphase_pairs_per_world(), 3),
        "solver_iterations": round(sim.solver_iterations_per_world(), 3),
        "solver_iterations_most": sim.solver_iterations_most(),
    }


def bench_train(env, train_cfg, task: str, iterations: int) -> dict:
    """PPO iterations (rollout + update) without logging; rsl_rl's own collection/learning split."""
    from hiercpg.rl.runner import Runner

    runner = Runner(env, train_cfg.to_rsl_rl(), task, log_dir=None, device=env.device)
    split = []
    runner.logger.after_log.append(lambda entry: split.append((entry["collect_time"], entry["learn_time"])))
    runner.learn(1)  # warm-up: allocations and first launches
    _sync(env.device)
    split.clear()
    start = time.perf_counter()
    runner.learn(iterations)
    _sync(env.device)
    seconds = time.perf_counter() - start
    steps = iterations * train_cfg.num_steps_per_env * env.num_envs
    collect = sum(c for c, _ in split) / len(split)
    learn = sum(lt for _, lt in split) / len(split)
    return _row("train", env, steps / seconds, collect_s=round(collect, 4), learn_s=round(learn, 4))


def bench_cold_start(task: str, num_envs: int, device: str) -> dict:
    """Launch train.py for one iteration with an empty kernel cache; time until it exits."""
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as logs:
        # Both kernel caches empty: warp's and torch.compile's (used when the task compiles its env step).
        env = dict(os.environ, WARP_CACHE_PATH=cache, TORCHINDUCTOR_CACHE_DIR=cache, PYTHONUNBUFFERED="1")
        cmd = [
            sys.executable,
            str(ROOT_DIR / "train.py"),
            "--task",
            task,
            "--num_envs",
            str(num_envs),
            "--max_iterations",
            "1",
            "--device",
            device,
            "--log_root",
            logs,
        ]
        start = time.perf_counter()
        result = subprocess.run(cmd, env=env, capture_output=True, text=True)
        seconds = time.perf_counter() - start
    if result.returncode != 0:
        raise RuntimeError(f"cold-start run failed: {result.stderr.strip().splitlines()[-1:]}")
    # train.py says when the env and runner were ready ("... s after launch"): the rest is the first iteration.
    ready = re.search(r"\(([0-9.]+) s after launch", result.stdout)
    split = {"seconds_to_ready": float(ready.group(1))} if ready else {}
    return {"row": "cold", "num_envs": num_envs, "seconds_to_first_iteration": round(seconds, 1), **split}


def _row(kind: str, env, policy_steps_per_s: float, **extra: object) -> dict:
    return {
        "row": kind,
        "num_envs": env.num_envs,
        "policy_steps_per_s": round(policy_steps_per_s),
        "physics_steps_per_s": round(policy_steps_per_s * env.cfg.decimation),
        "nconmax": env.cfg.sim.nconmax,
        "njmax": env.cfg.sim.njmax,
        **extra,
    }


def main(argv: list[str] | None = None) -> list[dict]:
    """Print the benchmark table (or JSON rows); returns the rows."""
    parser = ArgumentParser(prog="python -m hiercpg.bench", description=__doc__)
    parser.add_argument("--task", default="a1_spinal")
    parser.add_argument("--num_envs", type=positive_int, nargs="+", help="default: 4096 16384 on a GPU, 16 on a CPU")
    parser.add_argument("--device", default=None)
    parser.add_argument("--steps", type=positive_int, default=None, help="timed policy steps per row")
    parser.add_argument("--train_iterations", type=positive_int, default=3)
    parser.add_argument("--cold_start", action="store_true", help="also time a cold start of train.py")
    parser.add_argument("--json", action="store_true", help="one JSON object per row")
    parser.add_argument("--spinal_checkpoint", help="a1_descending: the frozen spinal actor")
    parser.add_argument(
        "--variants",
        nargs="+",
        choices=list(VARIANTS),
        help="env step variants (one env and train row each); default: all three on a GPU, eager on a CPU",
    )
    parser.add_argument(
        "--contact_sensor_maxmatch",
        type=positive_int,
        help="contacts one contact sensor may match per world (SimulationCfg; default: the model's 64)",
    )
    add_config_overrides(parser)
    parser.add_argument(
        "--native_ccd",
        choices=["on", "off"],
        help="every row's engine collides box pairs by GJK/EPA (on) or by MuJoCo's primitive test (off, "
        "mjDSBL_NATIVECCD); default: the task's",
    )
    parser.add_argument(
        "--window_columns",
        type=positive_int,
        help="curriculum tasks: box columns a side placed around each robot (default: the task's)",
    )
    parser.add_argument(
        "--sensors_every_substep",
        action="store_true",
        help="the env evaluates MuJoCo's sensors at every substep, as raw_flat does (default: the last one only)",
    )
    parser.add_argument(
        "--inductor",
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="torch._inductor.config options for the compiled variant, e.g. combo_kernels=True (default: torch's)",
    )
    parser.add_argument(
        "--ppo",
        nargs="+",
        default=["hiercpg.rl.ppo:GraphedPPO", "hiercpg.rl.ppo:SyncFreePPO", "PPO"],
        help="PPO classes of the train rows (default: ours, graphed and sync-free, and rsl_rl's)",
    )
    args = parser.parse_args(argv)
    from hiercpg.rl.ppo import check_ppo_class
    from hiercpg.sim import resolve_device
    from hiercpg.tasks import get_task

    try:
        task = get_task(args.task)
        device = resolve_device(args.device)
        for name in args.ppo:  # before any row is measured
            check_ppo_class(name)
        inductor = inductor_options(args.inductor)
    except ValueError as error:
        fail(str(error))
    on_gpu = device.startswith("cuda")
    sizes = args.num_envs or ([4096, 16384] if on_gpu else [16])
    steps = args.steps or (200 if on_gpu else 20)
    card = torch.cuda.get_device_name(device) if on_gpu else "cpu"
    variants = args.variants or (list(VARIANTS) if on_gpu else ["eager"])
    rows = []
    row_out = sys.stdout  # the rows only: what the measured code prints (rsl_rl's model summaries) goes to stderr
    if args.window_columns and not hasattr(task.make_env_cfg().terrain, "window_columns"):
        fail(f"--window_columns: task '{task.name}' has no box terrain")
    flags = {  # the bench's own flags as config fields, also written into every row
        "sim.contact_sensor_maxmatch": args.contact_sensor_maxmatch,
        "sim.sensors_every_substep": args.sensors_every_substep or None,
        "sim.native_ccd": None if args.native_ccd is None else args.native_ccd == "on",
        "terrain.window_columns": args.window_columns,
        "spinal_checkpoint": args.spinal_checkpoint,
    }
    flags = {field: value for field, value in flags.items() if value is not None}
    items = [f"{field}={json.dumps(value)}" for field, value in flags.items()] + config_overrides(args)
    try:
        overrides.apply(task.make_env_cfg(), items)  # every row's engine (the raw rows' too): refused before any
    except ValueError as error:
        fail(str(error))
    row_flags = {field.rpartition(".")[2]: value for field, value in flags.items() if field != "spinal_checkpoint"}
    for name in ("nconmax", "njmax"):
        if getattr(args, name):
            row_flags[name] = getattr(args, name)
    if args.solver_iterations:  # under its own name: "solver_iterations" is the measured mean of the rows
        row_flags["solver_iterations_cap"] = args.solver_iterations
    if args.overrides:
        row_flags["overrides"] = list(args.overrides)
    if inductor:
        row_flags["inductor"] = inductor

    with contextlib.redirect_stdout(sys.stderr), inductor_config.patch(inductor):
        for row in _measured_rows(task, device, sizes, steps, variants, items, args):
            rows.append({"task": task.name, "device": card, **row_flags, **row})
            _emit(rows[-1], args.json, row_out)
    return rows


def inductor_options(items: list[str]) -> dict:
    """`KEY=VALUE` strings as torch._inductor.config options (VALUE a Python literal, else a string); a key
    inductor does not have, or an item without "=", is a ValueError that names it."""
    options = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--inductor takes KEY=VALUE (got '{item}')")
        try:
            value = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            value = text
        try:
            with inductor_config.patch({key: value}):
                pass
        except AttributeError:
            raise ValueError(f"torch._inductor.config has no option '{key}' (torch {torch.__version__})") from None
        options[key] = value
    return options


def _measured_rows(task, device: str, sizes: list[int], steps: int, variants: list[str], items: list[str], args):
    """Every row, in the order it is measured (raw, physics, then env, physics_in_env and train per variant).

    A variant that raises (a compile that fails at run time, say) gives one row with its error in place of its
    own rows, and the variants after it still run."""
    for num_envs in sizes:
        baseline: dict = {}  # the raw engine's rows, measured once per size in the first variant's env
        for variant in variants:
            rows = _variant_rows(task, device, num_envs, steps, variant, items, args, baseline)
            try:
                yield from rows
            except RuntimeError as error:
                reason = f"{type(error).__name__}: {first_line(error, limit=300)}"
                warn(f"bench variant '{variant}' failed at {num_envs} envs: {reason}")
                yield {"row": "env", "num_envs": num_envs, "variant": variant, "error": reason}
            gc.collect()  # the env's graphs and warp arrays, before the next env takes the memory
    if args.cold_start:
        yield bench_cold_start(task.name, sizes[0], device)


def _variant_rows(task, device: str, num_envs: int, steps: int, variant: str, items: list[str], args, baseline):
    """The rows of one env variant (and, into `baseline`, the raw engine's, if no variant measured them yet)."""
    from hiercpg.terrain.flat import FlatTerrain

    capture, compile_blocks = VARIANTS[variant]
    env_cfg = overrides.apply(task.make_env_cfg(), items)
    sim = dataclasses.replace(
        env_cfg.sim, capture_env_step=capture, compile_env_step="always" if compile_blocks else "off"
    )
    env_cfg = dataclasses.replace(env_cfg, num_envs=num_envs, sim=sim)
    env = task.make_env(env_cfg, device)
    if not baseline:  # the same engine baselines for every env variant
        baseline["raw"] = bench_raw(env, steps)
        yield baseline["raw"]
        if not isinstance(env.terrain, FlatTerrain):
            yield bench_raw(env, steps, on_terrain=True)
        yield bench_physics(env, steps)
    raw = baseline["raw"]
    env_row = bench_env(env, steps)
    env_row["ratio_to_raw"] = round(env_row["policy_steps_per_s"] / raw["policy_steps_per_s"], 3)
    loaded = bench_physics_in_env(env, steps)
    env_row["ratio_to_physics_in_env"] = round(env_row["policy_steps_per_s"] / loaded["policy_steps_per_s"], 3)
    yield {**env_row, "variant": variant}
    yield {**loaded, "variant": variant}
    for ppo in args.ppo:
        base = task.make_train_cfg()
        train_cfg = dataclasses.replace(base, algorithm=dataclasses.replace(base.algorithm, class_name=ppo))
        yield {**bench_train(env, train_cfg, task.name, args.train_iterations), "variant": variant, "ppo": ppo}


def _emit(row: dict, as_json: bool, out) -> None:
    text = json.dumps(row) if as_json else " | ".join(f"{k}={v}" for k, v in row.items())
    print(text, file=out, flush=True)


if __name__ == "__main__":
    main()
