#!/usr/bin/env bash
# Proves the library's vector kernels compile off x86: every source under src/ that uses x86 vector
# code (intrinsics, target attributes, CPU builtins) or the 8-lane helpers is compiled for aarch64
# (syntax and warnings only; needs g++-aarch64-linux-gnu). There ANAMORPH_X86_SIMD is 0 (see
# src/core/simd_lanes.h), so an unguarded intrinsic is an error here. The x86 build with
# -DANAMORPH_X86_SIMD=OFF runs the same portable paths; this check covers what that build cannot
# (an x86 compiler accepts an unguarded intrinsic).
set -euo pipefail
cd "$(dirname "$0")/.."
CXX=${CXX_AARCH64:-aarch64-linux-gnu-g++}
if ! command -v "$CXX" > /dev/null; then
  echo "check_portable.sh: $CXX not found (apt-get install g++-aarch64-linux-gnu)" >&2
  exit 1
fi
mapfile -t files < <(grep -rlE 'immintrin|x86intrin|__attribute__\(\(target|__builtin_cpu_supports|_mm(256|512)?_|core/simd_lanes\.h' \
  --include='*.cpp' src | sort)
if [ "${#files[@]}" -eq 0 ]; then
  echo "check_portable.sh: no vector kernels found under src/" >&2
  exit 1
fi
status=0
for f in "${files[@]}"; do
  # /usr/include last: the library's header-only dependencies (Eigen, TBB) are the same on every
  # architecture; the C and C++ runtime headers come from the cross toolchain.
  if "$CXX" -std=c++20 -fsyntax-only -Wall -Wextra -Wshadow -Wno-unused-parameter -Werror -Iinclude -Isrc \
      -isystem /usr/include/eigen3 -idirafter /usr/include "$f"; then
    echo "aarch64 ok: $f"
  else
    echo "aarch64 FAILED: $f" >&2
    status=1
  fi
done
exit $status
