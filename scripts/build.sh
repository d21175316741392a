#!/usr/bin/env bash
# Configures and builds Anamorph (Release) into build/. Extra arguments go to CMake's configure step.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
jobs=${ANAMORPH_JOBS:-$(nproc)}
# ccache, where installed, makes rebuilds of other checkouts cheap; paths below the checkout's parent
# are hashed relative, so two clones share the cache.
launcher=()
if command -v ccache >/dev/null; then
  export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$(dirname "$root")}
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
cmake -S "$root" -B "$root/build" -G Ninja -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" "$@"
cmake --build "$root/build" -j "$jobs"
