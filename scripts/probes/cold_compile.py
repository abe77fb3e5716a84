"""Launch to first env step with an empty warp kernel cache: the step's warp modules compiled in parallel
before the env is built (SimulationCfg.preload_kernels, the default) or one at a time at first launch:

    WARP_CACHE_PATH=$(mktemp -d) python scripts/probes/cold_compile.py [--lazy] [--device cuda]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

started = time.perf_counter()

import torch  # noqa: E402

from hiercpg.registry import get_task  # noqa: E402 (imports every module that holds kernels)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--lazy", action="store_true", help="no parallel preload (warp's own behaviour)")
    parser.add_argument("--task", default="a1_spinal")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--num_envs", type=int, default=8)
    args = parser.parse_args()
    print(f"imports (torch, warp, mujoco_warp, hiercpg): {time.perf_counter() - started:.1f} s", flush=True)
    task = get_task(args.task)
    cfg = task.make_env_cfg()
    sim = dataclasses.replace(cfg.sim, preload_kernels=not args.lazy)
    env = task.env_class(dataclasses.replace(cfg, num_envs=args.num_envs, sim=sim), args.device)
    print(f"env built (first physics step and graph captures): {time.perf_counter() - started:.1f} s", flush=True)
    env.step(torch.zeros(args.num_envs, env.num_actions, device=args.device))
    mode = "lazy" if args.lazy else "preloaded"
    print(f"{mode}: first env step {time.perf_counter() - started:.1f} s after launch", flush=True)


if __name__ == "__main__":
    main()
