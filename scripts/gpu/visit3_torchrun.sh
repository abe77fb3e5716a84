#!/usr/bin/env bash
# Next GPU visit, call 4 (same warm machine): the CUDA-graph env step (tests, then the benchmark with the
# env step eager and captured, phase 1 and the curriculum terrain), the distributed code path through
# torchrun with one rank next to the plain run of the same size (issue 6's single-GPU step), kernel cache.
set -uo pipefail
export PYTHONUNBUFFERED=1
res=$(mktemp -d)
timeout 90 python -m pytest -q -p no:cacheprovider tests/test_torch_graph.py 2>&1 | tail -15 | tee "$res/graph_tests.txt"
timeout 130 python -m hiercpg.bench --task a1_spinal --num_envs 4096 16384 --json 2>&1 | grep -E '^\{|warning|Error' \
  | tee "$res/bench_spinal.jsonl"
timeout 110 python -m hiercpg.bench --task a1_descending --num_envs 4096 --json 2>&1 | grep -E '^\{|warning|Error' \
  | tee "$res/bench_descending.jsonl"
args=(--task a1_spinal --num_envs 4096 --max_iterations 40 --headless --log_root "$PWD/logs_ddp")
timeout 80 python train.py "${args[@]}" --run_name single > "$res/single.log" 2>&1
timeout 100 torchrun --standalone --nproc_per_node=1 train.py "${args[@]}" --run_name ddp1 --distributed \
  > "$res/ddp1.log" 2>&1
echo "torchrun rc=$?"
for f in single ddp1; do echo "== $f"; grep -E "hiercpg:|Steps per second|Learning iteration 39/" "$res/$f.log" | tail -4; done
tar czf "$OUT/call4.tgz" -C "$res" .
tar czf "$OUT/warp_cache.tgz" -C ~/.cache/warp .
