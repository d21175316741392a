#!/usr/bin/env bash
# The main job: installs what is missing, builds, and runs Anamorph on its bundled demo model.
# Results go to out/ (or the folder given as the first argument).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/out}
bash "$root/scripts/install-deps.sh"
bash "$root/scripts/build.sh" -DANAMORPH_BUILD_BENCH=OFF
mkdir -p "$out"
"$root/build/apps/cli/anamorph" render demo --view=-60,10 --view=0,10 --view=60,10 --view=180,30 \
  --size 400x400 -o "$out/demo_views.png" --mask "$out/demo_masks.png"
echo "demo: results in $out"
