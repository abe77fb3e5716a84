"""Launch to first env step with warp's kernels compiled lazily (one module at a time, as first launched)
or preloaded in parallel threads first (wp.force_load). Run it with an empty cache:

    WARP_CACHE_PATH=$(mktemp -d) python scripts/probes/cold_compile.py --workers 0
    WARP_CACHE_PATH=$(mktemp -d) python scripts/probes/cold_compile.py --workers 2 [--device cuda]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

started = time.perf_counter()

import torch  # noqa: E402
import warp as wp  # noqa: E402

from hiercpg.registry import get_task  # noqa: E402 (imports every module that holds kernels)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--workers", type=int, default=0, help="0: lazy (the default behaviour)")
    parser.add_argument("--task", default="a1_spinal")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--num_envs", type=int, default=8)
    args = parser.parse_args()
    wp.config.quiet = True
    print(f"imports (torch, warp, mujoco_warp, hiercpg): {time.perf_counter() - started:.1f} s", flush=True)
    task = get_task(args.task)
    if args.workers:
        wp.init()
        wp.force_load(device=args.device, max_workers=args.workers)
        print(f"parallel preload of every warp module: {time.perf_counter() - started:.1f} s", flush=True)
    cfg = dataclasses.replace(task.make_env_cfg(), num_envs=args.num_envs)
    env = task.env_class(cfg, args.device)
    print(f"env built (first physics step and graph captures): {time.perf_counter() - started:.1f} s", flush=True)
    env.step(torch.zeros(args.num_envs, env.num_actions, device=args.device))
    print(f"workers={args.workers}: first env step {time.perf_counter() - started:.1f} s after launch", flush=True)


if __name__ == "__main__":
    main()
