"""How many torch operations one env step issues besides the physics graph, eager vs torch.compile'd.

    python scripts/probes/op_count.py [--task a1_spinal] [--num_envs 64] [--steps 5]

Counted on warp's CPU device with torch's profiler (each top-level aten op is one kernel launch on a GPU;
a compiled region launches the kernels inductor generated for it); the physics is one warp graph launch
either way, so it is not counted.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses

import torch
from torch.profiler import ProfilerActivity, profile

from hiercpg.registry import get_task


def count(task_name: str, num_envs: int, steps: int, compile_mode: str) -> tuple[float, collections.Counter, int]:
    """(top-level torch ops per step, their names, kernels inductor generated for the compiled blocks)."""
    from torch._inductor import metrics

    metrics.reset()
    task = get_task(task_name)
    cfg = task.make_env_cfg()
    cfg = dataclasses.replace(cfg, num_envs=num_envs, sim=dataclasses.replace(cfg.sim, compile_env_step=compile_mode))
    env = task.env_class(cfg, "cpu")
    actions = torch.zeros(num_envs, env.num_actions)
    for _ in range(3):  # compile, warm up
        env.step(actions)
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(steps):
            env.step(actions)
    # Top-level ops only: an aten op called by another op (or by a compiled kernel's wrapper) is not a launch.
    names = collections.Counter()
    for event in prof.events():
        top_level = event.cpu_parent is None or event.cpu_parent.name.startswith("Torch-Compiled")
        if top_level and event.name.startswith(("aten::", "Torch-Compiled")):
            names[event.name] += 1
    return sum(names.values()) / steps, names, metrics.generated_kernel_count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", default="a1_spinal")
    parser.add_argument("--num_envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=5)
    args = parser.parse_args()
    for mode in ("off", "always"):
        per_step, names, kernels = count(args.task, args.num_envs, args.steps, mode)
        top = ", ".join(f"{n} {c // args.steps}" for n, c in names.most_common(6))
        fused = f"; the compiled regions hold {kernels} generated kernels" if kernels else ""
        print(f"{args.task} compile={mode}: {per_step:.0f} torch ops per env step{fused} (most: {top})", flush=True)


if __name__ == "__main__":
    main()
