#!/usr/bin/env bash
# Configures and builds Anamorph (Release) into build/. Arguments go to CMake's configure step, except
# `--target NAME` (repeatable), which builds only those targets (default: all).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
jobs=${ANAMORPH_JOBS:-$(nproc)}
configure=()
targets=()
while [ $# -gt 0 ]; do
  if [ "$1" = "--target" ] && [ $# -ge 2 ]; then
    targets+=(--target "$2")
    shift 2
  else
    configure+=("$1")
    shift
  fi
done
# ccache, where installed, makes rebuilds of other checkouts cheap; paths below the checkout's parent
# are hashed relative, so two clones share the cache.
launcher=()
if command -v ccache >/dev/null; then
  export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$(dirname "$root")}
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
cmake -S "$root" -B "$root/build" -G Ninja -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" "${configure[@]}"
cmake --build "$root/build" -j "$jobs" "${targets[@]}"
