#!/usr/bin/env bash
# The test command: installs what is missing, builds everything, runs the whole test suite.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/install-deps.sh"
bash "$root/scripts/build.sh"
cd "$root/build"
ctest --output-on-failure -j "${ANAMORPH_JOBS:-$(nproc)}"
