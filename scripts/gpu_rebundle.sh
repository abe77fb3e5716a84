#!/usr/bin/env bash
# Re-pack the GPU bundle that ../shared/tools/gpu-bundle wrote into .gpu/ so that each part fits beside the
# tracked tree in one device call (64 MiB in all). Drops what no GPU job imports (mujoco's docs, glfw: the GPU
# machine renders nothing), recompresses with xz -9e (~4.5 min on 2 cores), and splits into as few parts as fit
# beside the tree, the last one smaller, to ride with the job beside the warp kernel cache. stage.sh learns the
# count. On the GPU machine: each part but the last in a call of its own (`bash .gpu/stage.sh`, carrying that
# part and stage.sh), then the last part with the job (`bash .gpu/stage.sh && export PYTHONPATH=/tmp/site:$PWD
# && BUDGET=560 bash scripts/gpu_job.sh 'JOB' ...`).
#
#   ../shared/tools/gpu-bundle && bash scripts/gpu_rebundle.sh
#   bash scripts/gpu_rebundle.sh --resplit   # parts this script made, split again for today's tree (seconds)
set -euo pipefail
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
if [ "${1:-}" = "--resplit" ]; then
  cat .gpu/part-* > "$tmp/site.tar.xz"
else
  cat .gpu/part-* | xz -d | tar -C "$tmp" -xf -
  rm -rf "$tmp/site/mujoco/doc" "$tmp/site/glfw"
  tar -C "$tmp" -cf - site | xz -T2 -9e > "$tmp/site.tar.xz"
fi
# The device tool counts what the files take on disk (whole blocks), not their byte sizes.
tree=$(git ls-files -z | du -c -B1 --files0-from=- | tail -1 | cut -f1)
room=$((64 * 1048576 - tree - 1048576))  # 1 MiB for stage.sh, block rounding and files not yet committed
[ "$room" -gt 0 ] || { echo "gpu_rebundle: the tracked tree ($tree B) leaves no room in a call" >&2; exit 1; }
# Every part but the last fills a call; the last, smaller one rides with the job, and the warp kernel cache
# with it where both fit.
rm -f .gpu/part-*
split -b "$room" -a 2 "$tmp/site.tar.xz" .gpu/part-
parts=$(ls .gpu/part-* | wc -l)
last=$(stat -c %s "$(ls .gpu/part-* | tail -1)")
sed -i "s/-lt [0-9]* /-lt $parts /; s/of [0-9]* parts/of $parts parts/" .gpu/stage.sh
# The warp kernel cache (.gpu/warp_cache.tgz) may ride with any of the calls, a staging one too: stage.sh
# keeps it in /tmp/gpu, where scripts/gpu_job.sh looks for it.
grep -q warp_cache .gpu/stage.sh ||
  sed -i '/^mkdir -p \/tmp\/gpu$/a [ -f .gpu/warp_cache.tgz ] \&\& cp .gpu/warp_cache.tgz /tmp/gpu/' .gpu/stage.sh
cache=0
[ -f .gpu/warp_cache.tgz ] && cache=$(stat -c %s .gpu/warp_cache.tgz)
if [ $((last + cache)) -le "$room" ]; then where="the last part, with the job"; else where="a staging call of its own"; fi
echo "gpu_rebundle: $parts parts ($(stat -c %s .gpu/part-aa) B, the last $last B) beside a tracked tree of $tree B" \
  "(64 MiB a call); carry .gpu/warp_cache.tgz ($cache B) with $where"
