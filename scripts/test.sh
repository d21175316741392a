#!/usr/bin/env bash
# The test command: installs what is missing (the demo's packages and the tests'), builds everything
# (library, CLI, studio, Python module, tests, benchmarks), runs the whole test suite. Extra arguments
# go to the CMake configure step (.ci/run passes -DANAMORPH_WERROR=ON).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/install-deps.sh" --test
# Everything on (the demo may have configured build/ with less).
bash "$root/scripts/build.sh" -DANAMORPH_BUILD_TESTS=ON -DANAMORPH_BUILD_BENCH=ON -DANAMORPH_BUILD_STUDIO=ON \
  -DANAMORPH_BUILD_PYTHON=ON "$@"
cd "$root/build"
ctest --output-on-failure -j "${ANAMORPH_JOBS:-$(nproc)}"
