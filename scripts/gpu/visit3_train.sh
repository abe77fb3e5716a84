#!/usr/bin/env bash
# Next GPU visit, call 2 (after staging the bundle): train the descending policy from the committed spinal
# policy for T_TRAIN seconds (TRAIN_ARGS: more train.py flags, e.g. --resume --checkpoint FILE) (cold kernel cache unless .gpu/warp_cache.tgz is carried). Checkpoints every 50.
set -uo pipefail
export PYTHONUNBUFFERED=1
[ -f .gpu/warp_cache.tgz ] && mkdir -p ~/.cache/warp && tar xzf .gpu/warp_cache.tgz -C ~/.cache/warp
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader | tee "$OUT/gpu.txt"
timeout "${T_TRAIN:-540}" python train.py --task a1_descending --num_envs "${NUM_ENVS:-4096}" --max_iterations 5000 \
  --headless --run_name gpu ${TRAIN_ARGS:-} > desc_train.log 2>&1
run=$(ls -d logs/a1_descending/*_gpu | tail -1)
cp desc_train.log "$run/train.log"
tar czf "$OUT/desc_run.tgz" -C "$run" config.json train.log \
  $(cd "$run" && ls events.out.* && ls model_*.pt | sort -t_ -k2 -n | tail -1)
grep -E "hiercpg:" desc_train.log; grep -E "Learning iteration|Curriculum" desc_train.log | tail -7
