#!/usr/bin/env bash
# The main job: installs what is missing, builds, and runs Anamorph's whole pipeline on its bundled
# demo model (`anamorph demo`). Results go to out/demo/ (or the folder given as the first argument).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/out/demo}
bash "$root/scripts/install-deps.sh"
bash "$root/scripts/build.sh" -DANAMORPH_BUILD_BENCH=OFF
"$root/build/apps/cli/anamorph" demo -o "$out"
echo "demo: results in $out (open contact_sheet.png and turntable.gif)"
