#!/usr/bin/env bash
# Next GPU visit, call 3 (same warm machine): export the newest descending checkpoint, the three experiments,
# then, while BUDGET seconds last: the CUDA-graph env-step tests, the benchmark with the env step eager and
# captured (curriculum terrain, then phase 1), torchrun with one rank next to the plain run (issue 6).
# Everything is re-packed into $OUT/results.tgz after each step ($OUT takes 8 files; a kill keeps the last).
set -uo pipefail
export PYTHONUNBUFFERED=1
budget=${BUDGET:-480}
res=$(mktemp -d)
pack() { tar czf "$OUT/results.tgz" -C "$res" .; }
left() { [ $((budget - SECONDS)) -gt "$1" ]; }
run=$(ls -d logs/a1_descending/*_gpu* | tail -1)
model=$(ls "$run"/model_*.pt | awk -F'model_' '{print $NF" "$0}' | sort -n | tail -1 | cut -d' ' -f2)
python -m hiercpg.export --task a1_descending --checkpoint "$model" --out_dir "$res/exported" \
  --actor_out "$res/a1_descending.pt" 2>&1 | grep export:
pack
exp() { timeout "$1" python -m hiercpg.experiments."$2" --checkpoint "$res/a1_descending.pt" --json --out "$res" \
  2>&1 | grep -E '^\{|rror' > "$res/$2.jsonl"; echo "$2 done at ${SECONDS}s"; pack; }
exp 170 rough_course
exp 150 delays
exp 90 flat_ablation
left 60 && { timeout 60 python -m pytest -q -p no:cacheprovider tests/test_torch_graph.py 2>&1 | tail -15 \
  > "$res/graph_tests.txt"; pack; }
left 70 && { timeout 80 python -m hiercpg.bench --task a1_descending --num_envs 4096 --json 2>&1 \
  | grep -E '^\{|warning|rror' > "$res/bench_descending.jsonl"; pack; }
left 60 && { timeout 70 python -m hiercpg.bench --task a1_spinal --num_envs 4096 --json 2>&1 \
  | grep -E '^\{|warning|rror' > "$res/bench_spinal.jsonl"; pack; }
args=(--task a1_spinal --num_envs 4096 --max_iterations 20 --headless --log_root "$PWD/logs_ddp")
left 50 && { timeout 50 torchrun --standalone --nproc_per_node=1 train.py "${args[@]}" --run_name ddp1 --distributed \
  > "$res/ddp1.log" 2>&1; echo "torchrun rc=$?" >> "$res/ddp1.log"; pack; }
left 40 && { timeout 40 python train.py "${args[@]}" --run_name single > "$res/single.log" 2>&1; pack; }
cat "$res"/*.jsonl "$res"/graph_tests.txt 2>/dev/null | cut -c1-300 | head -60
grep -hE "Steps per second|torchrun rc|hiercpg:" "$res"/ddp1.log "$res"/single.log 2>/dev/null | tail -8
echo "finished at ${SECONDS}s"
