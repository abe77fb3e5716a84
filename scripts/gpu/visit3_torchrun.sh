#!/usr/bin/env bash
# Next GPU visit, call 4 (same warm machine): the distributed code path through torchrun with one rank, next
# to the plain single-process run of the same size (issue 6's single-GPU step), then keep the kernel cache.
set -uo pipefail
export PYTHONUNBUFFERED=1
args=(--task a1_spinal --num_envs 4096 --max_iterations 40 --headless --log_root "$PWD/logs_ddp")
timeout 100 python train.py "${args[@]}" --run_name single > single.log 2>&1
timeout 120 torchrun --standalone --nproc_per_node=1 train.py "${args[@]}" --run_name ddp1 --distributed > ddp1.log 2>&1
echo "torchrun rc=$?"
for f in single ddp1; do echo "== $f"; grep -E "hiercpg:|Steps per second|Learning iteration 39/" $f.log | tail -4; done
tar czf "$OUT/ddp_logs.tgz" single.log ddp1.log
tar czf "$OUT/warp_cache.tgz" -C ~/.cache/warp .
