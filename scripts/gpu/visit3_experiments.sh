#!/usr/bin/env bash
# Next GPU visit, call 3 (same warm machine): export the newest descending checkpoint, run the three
# experiments. Everything is packed into $OUT/results.tgz ($OUT takes 8 files).
set -uo pipefail
export PYTHONUNBUFFERED=1
res=$(mktemp -d)
run=$(ls -d logs/a1_descending/*_gpu* | tail -1)
model=$(ls "$run"/model_*.pt | awk -F'model_' '{print $NF" "$0}' | sort -n | tail -1 | cut -d' ' -f2)
python -m hiercpg.export --task a1_descending --checkpoint "$model" --out_dir "$res/exported" \
  --actor_out "$res/a1_descending.pt" 2>&1 | grep export:
exp() { timeout "$1" python -m hiercpg.experiments."$2" --checkpoint "$res/a1_descending.pt" --json --out "$res" \
  2>&1 | grep '^{' > "$res/$2.jsonl"; }
exp 120 flat_ablation
exp 200 rough_course
exp 230 delays
tar czf "$OUT/results.tgz" -C "$res" .
cat "$res"/*.jsonl | head -40
