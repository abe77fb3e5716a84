#!/usr/bin/env bash
# GPU visit, call 2 (same warm machine): evaluate the newest spinal run, benchmark, keep the kernel cache.
set -uo pipefail
export PYTHONUNBUFFERED=1
run=$(ls -d logs/a1_spinal/*_gpu | tail -1)
model=$(ls "$run"/model_*.pt | awk -F"model_" "{print \$NF\" \"\$0}" | sort -n | tail -1 | cut -d" " -f2)
echo "evaluating $model"
python -m hiercpg.eval --task a1_spinal --checkpoint "$model" --json 2>&1 | grep '^{' | tee "$OUT/eval.jsonl"
python -m hiercpg.bench --task a1_spinal --json 2>&1 | grep '^{' | tee "$OUT/bench.jsonl"
tar czf - -C ~/.cache/warp . | split -b 15M - "$OUT/warp_cache.tgz.part-" && ls -la "$OUT"
