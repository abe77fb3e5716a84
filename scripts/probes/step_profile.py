"""Where one env step's device time goes: kernels grouped by the stage that launched them.

    python scripts/probes/step_profile.py [--task a1_spinal] [--num_envs 4096] [--steps 20] [--device cuda]
                                          [--compile] [--solver_iterations N]

Runs the env's step stages one by one under torch's profiler (CUDA activity on a GPU, CPU on warp's CPU
device) and prints, per stage, the device time per policy step and its largest kernels, next to the
wall-clock time of one whole env.step. The stages are those of LeggedEnv.step: the three torch blocks
(replayed as CUDA graphs when the task captures them), MuJoCo Warp's physics graph and its reset graph.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import time

import torch
from torch.profiler import ProfilerActivity, profile, record_function

from hiercpg.cli import add_solver_iterations_arg
from hiercpg.registry import get_task


def stages(env) -> dict:
    """The step's stages as callables, in order (LeggedEnv.step without its bookkeeping)."""

    def post_physics() -> None:
        env.state, env._step_out = env._post_physics_graph()

    return {
        "pre_physics (actions, CPG targets, boxes)": env._pre_physics_graph,
        "physics (decimation x CPG-PD + mjw.step)": env.sim.step,
        "post_physics (state, rewards, terminations, stats)": post_physics,
        "reset (mjw.reset_data)": lambda: env.sim.reset(env._step_out.dones),
        "post_reset (resets, height map, observations)": lambda: setattr(env, "state", env._post_reset_graph()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", default="a1_spinal")
    parser.add_argument("--num_envs", type=int, default=4096)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--top", type=int, default=5, help="kernels listed per stage")
    parser.add_argument("--compile", action="store_true", help="torch.compile the torch blocks (the bench's compiled)")
    add_solver_iterations_arg(parser, "the env's engine")
    args = parser.parse_args()
    task = get_task(args.task)
    cfg = task.make_env_cfg()
    sim = dataclasses.replace(
        cfg.sim,
        compile_env_step="always" if args.compile else cfg.sim.compile_env_step,
        solver_iterations=args.solver_iterations or cfg.sim.solver_iterations,
    )
    cfg = dataclasses.replace(cfg, num_envs=args.num_envs, sim=sim)
    env = task.env_class(cfg, args.device)
    actions = torch.zeros(args.num_envs, env.num_actions, device=args.device)
    on_gpu = args.device.startswith("cuda")
    sync = torch.cuda.synchronize if on_gpu else (lambda: None)
    for _ in range(5):  # capture the graphs, warm up
        env.step(actions.uniform_(-1.0, 1.0))
    sync()
    start = time.perf_counter()
    for _ in range(args.steps):
        env.step(actions.uniform_(-1.0, 1.0))
    sync()
    step_ms = (time.perf_counter() - start) / args.steps * 1e3
    activities = [ProfilerActivity.CPU, ProfilerActivity.CUDA] if on_gpu else [ProfilerActivity.CPU]
    with profile(activities=activities) as prof:
        for _ in range(args.steps):
            env._actions.copy_(actions.uniform_(-1.0, 1.0))
            for name, stage in stages(env).items():
                with record_function(name):
                    stage()
                    sync()  # the stage's kernels run inside its range, so their start times place them
    names = set(stages(env))
    per_stage: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    ranges = [(e.name, e.time_range.start, e.time_range.end) for e in prof.events() if e.name in names]
    wall_us = collections.Counter()  # each stage's range, launch gaps and syncs included
    for name, begin, end in ranges:
        wall_us[name] += end - begin
    for event in prof.events():
        if on_gpu:
            is_kernel = event.device_type.name == "CUDA"
        else:  # CPU: the top-level torch ops of each stage
            is_kernel = event.cpu_parent is not None and event.cpu_parent.name in names
        if not is_kernel or event.name in names:
            continue
        for name, begin, end in ranges:
            if begin <= event.time_range.start <= end:
                per_stage[name][event.name] += event.time_range.elapsed_us()
                break
    flags = f"compile={cfg.sim.compile_env_step}, solver cap {cfg.sim.solver_iterations}"
    print(f"{args.task}, {args.num_envs} envs, {args.device}, {flags}: env.step {step_ms:.3f} ms per policy step")
    total = 0.0
    for name in stages(env):
        kernels = per_stage[name]
        stage_ms = sum(kernels.values()) / args.steps / 1e3
        total += stage_ms
        top = ", ".join(f"{k[:48]} {v / args.steps:.0f} us" for k, v in kernels.most_common(args.top))
        wall_ms = wall_us[name] / args.steps / 1e3
        print(f"  {stage_ms:7.3f} ms ({wall_ms:6.3f} wall)  {len(kernels):3d} distinct kernels  {name}: {top}")
    print(f"  {total:7.3f} ms  device time of the stages per policy step")
    # The physics' cost depends on the state: solver iterations and contacts of the worlds the env made.
    niter = env.sim.data.solver_niter.numpy()
    print(
        f"  solver iterations per world (last substep): mean {niter.mean():.2f}, max {niter.max()}; "
        f"contacts per world {env.sim.contacts_per_world():.2f}"
    )


if __name__ == "__main__":
    main()
