#!/usr/bin/env bash
# CI's checks beyond the Release build and suite (scripts/test.sh), run by .ci/run after it:
#   format     clang-format on the files changed since .ci/lint-base    (scripts/check-format.sh)
#   sanitize   clang build with ASan + UBSan (and the fuzz targets) in build-asan/, and the test suites
#              under it
#   fuzz       each fuzz target briefly on its seeds (scripts/fuzz.sh, same build)
#   tidy       clang-tidy on the changed files, with build-asan/'s compile database (clang's flags, and
#              it holds the fuzz targets too)                            (scripts/check-tidy.sh)
# Every piece runs even when an earlier one failed; the script prints each piece's time and exits
# non-zero if any failed. Pieces can be picked: scripts/ci-extras.sh [PIECE...].
# ANAMORPH_FUZZ_SECONDS: seconds per fuzz target (default 6: about a minute for the nine targets).
set -uo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
jobs=${ANAMORPH_JOBS:-$(nproc)}
pieces=("$@")
[ ${#pieces[@]} -gt 0 ] || pieces=(format sanitize fuzz tidy)
asan_build="$root/build-asan"

configure_asan() {
  cmake --preset asan -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang -DANAMORPH_BUILD_FUZZ=ON
}

piece_format() { bash scripts/check-format.sh; }
piece_tidy() {
  [ -f "$asan_build/compile_commands.json" ] || configure_asan || return 1
  ANAMORPH_TIDY_BUILD="$asan_build" bash scripts/check-tidy.sh
}
piece_sanitize() {
  configure_asan && cmake --build "$asan_build" -j "$jobs" || return 1
  # The preset's test environment: leaks count, UBSan halts (see CMakePresets.json).
  (cd "$root" && ctest --preset asan -j "$jobs")
}
piece_fuzz() {
  [ -f "$asan_build/CMakeCache.txt" ] || configure_asan || return 1
  ANAMORPH_FUZZ_BUILD="$asan_build" ANAMORPH_FUZZ_SEED="${ANAMORPH_FUZZ_SEED:-1}" \
    bash scripts/fuzz.sh "${ANAMORPH_FUZZ_SECONDS:-6}"
}

failed=()
summary=()
for p in "${pieces[@]}"; do
  if ! declare -F "piece_$p" >/dev/null; then
    echo "ci-extras: unknown piece '$p' (format sanitize fuzz tidy)" >&2
    exit 2
  fi
  echo "=== ci-extras: $p"
  start=$(date +%s)
  if "piece_$p"; then status=ok; else status=FAILED; failed+=("$p"); fi
  summary+=("$(printf '%-9s %-6s %5ds' "$p" "$status" $(($(date +%s) - start)))")
done
echo "=== ci-extras summary"
printf '  %s\n' "${summary[@]}"
if [ ${#failed[@]} -ne 0 ]; then
  echo "ci-extras: FAILED: ${failed[*]}"
  exit 1
fi
