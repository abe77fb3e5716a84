#!/usr/bin/env bash
# GPU visit, call 1 (after staging the bundle): train the spinal policy on a cold kernel cache.
# Writes under $OUT: gpu.txt, train.log, run.tgz (config, TensorBoard events, last checkpoints).
set -uo pipefail
export PYTHONUNBUFFERED=1
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/gpu.txt"
timeout "${TRAIN_SECONDS:-480}" python train.py --task a1_spinal --num_envs "${NUM_ENVS:-4096}" \
  --max_iterations 5000 --headless --run_name gpu > "$OUT/train.log" 2>&1
echo "train exit code $?"
run=$(ls -d logs/a1_spinal/*_gpu | tail -1)
models=$(cd "$run" && ls model_*.pt | sort -t_ -k2 -n | tail -2)
tar czf "$OUT/run.tgz" -C "$run" config.json $(cd "$run" && ls events.out.*) $models
grep -E "hiercpg:|Learning iteration" "$OUT/train.log" | tail -4
grep -A 30 "Learning iteration" "$OUT/train.log" | tail -32
