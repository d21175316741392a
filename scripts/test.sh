#!/usr/bin/env bash
# The test command: installs what is missing, builds everything, runs the whole test suite. Extra
# arguments go to the CMake configure step (.ci/run passes -DANAMORPH_WERROR=ON).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/install-deps.sh"
bash "$root/scripts/build.sh" "$@"  # extra arguments: CMake options
cd "$root/build"
ctest --output-on-failure -j "${ANAMORPH_JOBS:-$(nproc)}"
