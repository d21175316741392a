#!/usr/bin/env bash
# The main job: installs what the demo needs (scripts/packages.txt), builds the `anamorph` command line
# only, and runs the whole pipeline on the bundled demo model (`anamorph demo`). Results go to
# out/demo/ (or the folder given as the first argument). scripts/test.sh builds and tests the rest.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/out/demo}
bash "$root/scripts/install-deps.sh"
bash "$root/scripts/build.sh" -DANAMORPH_BUILD_TESTS=OFF -DANAMORPH_BUILD_BENCH=OFF -DANAMORPH_BUILD_STUDIO=OFF \
  -DANAMORPH_BUILD_PYTHON=OFF --target anamorph
"$root/build/apps/cli/anamorph" demo -o "$out"
echo "demo: results in $out (open contact_sheet.png and turntable.gif)"
