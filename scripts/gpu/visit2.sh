#!/usr/bin/env bash
# GPU visit 2, one call: resume the spinal run with the std cap, export and evaluate it, train phase 2
# from it (in parallel with the evaluation), then benchmark alone. Every stage has a timeout so that
# $OUT is filled whatever happens. Carried: .gpu/warp_cache.tgz, .gpu/model_450.pt.
set -uo pipefail
export PYTHONUNBUFFERED=1
N=${NUM_ENVS:-4096}
command -v nvidia-smi >/dev/null && mkdir -p ~/.cache/warp && tar xzf .gpu/warp_cache.tgz -C ~/.cache/warp 2>/dev/null && echo "warp cache restored"
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader > "$OUT/summary.txt"
latest() { ls "$1"/model_*.pt | awk -F'model_' '{print $NF" "$0}' | sort -n | tail -1 | cut -d' ' -f2; }

timeout "${T_SPINAL:-140}" python train.py --task a1_spinal --num_envs "$N" --max_iterations 3000 --headless \
  --resume --checkpoint .gpu/model_450.pt --run_name gpu_resume > spinal_train.log 2>&1
spinal_run=$(ls -d logs/a1_spinal/*_gpu_resume | tail -1)
spinal_model=$(latest "$spinal_run")
echo "spinal: $spinal_model" | tee -a "$OUT/summary.txt"
python -m hiercpg.export --task a1_spinal --checkpoint "$spinal_model" --out "$OUT/a1_spinal.pt" --device "${DEVICE:-cuda}" \
  2>&1 | grep export: | tee -a "$OUT/summary.txt"
cp "$OUT/a1_spinal.pt" logs/a1_spinal_actor.pt  # stays on the machine for a follow-up call

( timeout "${T_EVAL:-200}" python -m hiercpg.eval --task a1_spinal --checkpoint "$OUT/a1_spinal.pt" \
    --num_envs "${EVAL_ENVS:-100}" --json 2>&1 | grep '^{' > "$OUT/eval_spinal.jsonl" ) &
timeout "${T_DESC:-200}" python train.py --task a1_descending --num_envs "$N" --max_iterations 3000 --headless \
  --spinal_checkpoint "$OUT/a1_spinal.pt" --run_name gpu > desc_train.log 2>&1
wait
desc_run=$(ls -d logs/a1_descending/*_gpu | tail -1)
echo "descending: $(latest "$desc_run")" | tee -a "$OUT/summary.txt"

timeout "${T_BENCH:-90}" python -m hiercpg.bench --task a1_spinal ${BENCH_SIZES:+--num_envs $BENCH_SIZES} --json \
  2>&1 | grep '^{' > "$OUT/bench.jsonl"
timeout "${T_BENCH2:-40}" python -m hiercpg.bench --task a1_descending --num_envs "${BENCH_DESC:-4096}" --json \
  --spinal_checkpoint "$OUT/a1_spinal.pt" 2>&1 | grep '^{' >> "$OUT/bench.jsonl"

pack() {  # run folder -> tgz with config, events, the log and the two newest checkpoints
  local run=$1 log=$2 out=$3
  cp "$log" "$run/train.log"
  tar czf "$out" -C "$run" config.json train.log $(cd "$run" && ls events.out.* && ls model_*.pt | sort -t_ -k2 -n | tail -2)
}
pack "$spinal_run" spinal_train.log "$OUT/spinal_run.tgz"
pack "$desc_run" desc_train.log "$OUT/desc_run.tgz"
cat "$OUT/summary.txt" "$OUT/eval_spinal.jsonl" "$OUT/bench.jsonl"
grep -E "first iteration|Learning iteration" desc_train.log | tail -2
grep -E "Curriculum|Mean reward|episode length" desc_train.log | tail -8
