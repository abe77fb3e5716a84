#!/usr/bin/env bash
# Re-pack the GPU bundle that ../shared/tools/gpu-bundle wrote into .gpu/ so that each of its two parts fits
# beside the tracked tree in one device call (64 MiB in all): the tree is 22.6 MiB since session 21's
# policies, and the tool's 44 MiB parts no longer fit. Drops what no GPU job imports (mujoco's docs, glfw:
# the GPU machine renders nothing) and recompresses with xz -9e (~4.5 min on 2 cores): 81.7 MiB, two halves.
#
#   ../shared/tools/gpu-bundle && bash scripts/gpu_rebundle.sh
set -euo pipefail
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cat .gpu/part-* | xz -d | tar -C "$tmp" -xf -
rm -rf "$tmp/site/mujoco/doc" "$tmp/site/glfw"
tar -C "$tmp" -cf - site | xz -T2 -9e > "$tmp/site.tar.xz"
rm -f .gpu/part-*
split -n 2 -a 2 "$tmp/site.tar.xz" .gpu/part-
sed -i 's/-lt [0-9]* /-lt 2 /; s/of [0-9]* parts/of 2 parts/' .gpu/stage.sh
tree=$(git ls-files -z | xargs -0 stat -c %s | awk '{s+=$1} END {print s}')
part=$(stat -c %s .gpu/part-aa)
echo "tracked tree $tree B + part $part B = $((tree + part)) B of $((64 * 1048576)) B"
