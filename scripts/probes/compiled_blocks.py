"""Compile the env step's three torch blocks one by one and print the whole traceback of any that fails.

    python scripts/probes/compiled_blocks.py [--task a1_descending_climb] [--num_envs 4096] [--device cuda]
                                             [--blocks _pre_physics _post_physics _post_reset]

The env's own fallback (hiercpg.sim.TorchGraph) keeps only the first 300 characters of a compile failure. Here
each block is handed to torch.compile on its own, outside any CUDA graph, after one eager env step, and called
twice; `--blocks _post_physics` alone, in a fresh process, says whether a later failure needs an earlier one.
Session 33 (docs/results.md) found with it why the climbing task's compiled step failed on the GPU machine's torch
2.11: the frozen spinal actor ran under torch.inference_mode (pytorch/pytorch#169477), and the failed compile
broke the blocks compiled after it. It runs on the CPU too (`--device cpu --num_envs 8`).
"""

from __future__ import annotations

import argparse
import dataclasses
import time
import traceback

import torch

from hiercpg.registry import get_task

BLOCKS = ("_pre_physics", "_post_physics", "_post_reset")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="a1_descending_climb")
    parser.add_argument("--num_envs", type=int, default=4096)
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--blocks", nargs="+", choices=BLOCKS, default=list(BLOCKS))
    args = parser.parse_args()

    task = get_task(args.task)
    cfg = task.make_env_cfg()
    # Plain eager env: no capture, no compile; the probe compiles the blocks itself.
    sim = dataclasses.replace(cfg.sim, compile_env_step="off", capture_env_step=False)
    env = task.env_class(dataclasses.replace(cfg, num_envs=args.num_envs, sim=sim), args.device)
    env.step(torch.zeros(args.num_envs, env.num_actions, device=args.device))  # sets the blocks' inputs
    print(f"torch {torch.__version__}, {args.task}, {args.num_envs} envs on {args.device}", flush=True)
    for name in args.blocks:
        compiled = torch.compile(getattr(env, name), dynamic=False)
        start = time.perf_counter()
        try:
            for _ in range(2):  # the first call compiles, the second runs the compiled code as it is
                compiled()
            if args.device.startswith("cuda"):
                torch.cuda.synchronize()
            print(f"{name}: compiled and ran twice ({time.perf_counter() - start:.1f} s)", flush=True)
        except Exception:  # a probe: report whatever it was, then try the next block
            print(f"{name}: FAILED after {time.perf_counter() - start:.1f} s", flush=True)
            traceback.print_exc()


if __name__ == "__main__":
    main()
