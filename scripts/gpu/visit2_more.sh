#!/usr/bin/env bash
# GPU visit 2, follow-up call on the same warm machine: continue the phase-2 run for T_MORE seconds.
set -uo pipefail
export PYTHONUNBUFFERED=1
prev=$(ls -d logs/a1_descending/*_gpu | tail -1)
timeout "${T_MORE:-200}" python train.py --task a1_descending --num_envs "${NUM_ENVS:-4096}" --max_iterations 3000 \
  --headless --resume --load_run "$(basename "$prev")" --spinal_checkpoint logs/a1_spinal_actor.pt \
  --run_name gpu2 > desc2_train.log 2>&1
run=$(ls -d logs/a1_descending/*_gpu2 | tail -1)
cp desc2_train.log "$run/train.log"
tar czf "$OUT/desc2_run.tgz" -C "$run" config.json train.log \
  $(cd "$run" && ls events.out.* && ls model_*.pt | sort -t_ -k2 -n | tail -2)
grep -E "resumed|first iteration" desc2_train.log
grep -E "Learning iteration|Curriculum|Mean reward|episode length|fall" desc2_train.log | tail -10
