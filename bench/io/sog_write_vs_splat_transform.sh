#!/usr/bin/env bash
# Time of writing SOG for a 1M-splat capture: `anamorph convert IN.ply OUT.sog` beside splat-transform's
# `splat-transform IN.ply OUT.sog` (the version pinned in web/package.json, on this machine's CPU; it
# uses a GPU only for the SH k-means, and the capture has none), on the same file in one run. The
# capture is ../shared/data/splats/donut_fused.ply tiled to 1,003,728 splats (bench/io/tile_ply.mjs).
# Both times include reading the PLY. Prints a Markdown table (docs/performance.md).
#   bench/io/sog_write_vs_splat_transform.sh [ANAMORPH] [COUNT]
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
anamorph=${1:-$root/build/apps/cli/anamorph}
count=${2:-1000000}
capture=$root/../shared/data/splats/donut_fused.ply
peer=$root/web/node_modules/@playcanvas/splat-transform/bin/cli.mjs
for need in "$anamorph" "$capture" "$peer"; do
  [ -e "$need" ] || { echo "sog bench: missing $need" >&2; exit 1; }
done
command -v node >/dev/null || { echo "sog bench: node is not installed" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$anamorph" convert "$capture" "$work/capture.ply" >/dev/null
node "$root/bench/io/tile_ply.mjs" "$work/capture.ply" "$work/tiled.ply" "$count"
seconds() { local t0 t1; t0=$(date +%s.%N); "$@" >/dev/null; t1=$(date +%s.%N); awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.2f", b - a }'; }
ours=$(seconds "$anamorph" convert "$work/tiled.ply" "$work/ours.sog")
theirs=$(seconds node "$peer" -q -w -g cpu "$work/tiled.ply" "$work/theirs.sog")
echo "| writer | seconds | .sog bytes |"
echo "|---|---|---|"
echo "| anamorph convert | $ours | $(stat -c %s "$work/ours.sog") |"
echo "| splat-transform 3.10.2 | $theirs | $(stat -c %s "$work/theirs.sog") |"
echo "ratio anamorph / splat-transform: $(awk -v a="$ours" -v b="$theirs" 'BEGIN { printf "%.2f", a / b }')"
