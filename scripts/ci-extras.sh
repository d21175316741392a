#!/usr/bin/env bash
# CI's checks beyond the Release build and suite (scripts/test.sh), run by .ci/run after it:
#   format     clang-format on every C++ file of the tree              (scripts/check-format.sh --all)
#   sanitize   clang build with ASan + UBSan (and the fuzz targets) in build-asan/, and the GL-free test
#              suites under it (list below)
#   fuzz       each fuzz target briefly on its seeds (scripts/fuzz.sh, same build)
#   tidy       clang-tidy on the changed files, with build-asan/'s compile database (clang's flags, and
#              it holds the fuzz targets too)                            (scripts/check-tidy.sh)
# Every piece runs even when an earlier one failed; the script prints each piece's time and exits
# non-zero if any failed. Pieces can be picked: scripts/ci-extras.sh [PIECE...].
# ANAMORPH_FUZZ_SECONDS: seconds per fuzz target (default 6: about a minute for the ten targets).
set -uo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
jobs=${ANAMORPH_JOBS:-$(nproc)}
pieces=("$@")
[ ${#pieces[@]} -gt 0 ] || pieces=(format sanitize fuzz tidy)
asan_build="$root/build-asan"

configure_asan() {
  local launcher=()
  if command -v ccache >/dev/null; then
    export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$(dirname "$root")}
    launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
  fi
  # -DANAMORPH_X86_SIMD=OFF: clang 14 refuses the kernels' target-attributed AVX helpers called from
  # templates that are inlined into AVX functions only later ("AVX vector argument ... changes the
  # ABI"); the sanitizers check the portable paths, and the Release suites compare the vector paths
  # with them at every level.
  cmake --preset asan -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang -DANAMORPH_BUILD_FUZZ=ON \
    -DANAMORPH_X86_SIMD=OFF "${launcher[@]}"
}

piece_format() { bash scripts/check-format.sh --all; }
piece_tidy() {
  [ -f "$asan_build/compile_commands.json" ] || configure_asan || return 1
  ANAMORPH_TIDY_BUILD="$asan_build" bash scripts/check-tidy.sh
}
# The suites that run under the sanitizers: every GL-free one (the GL suites run on llvmpipe, whose
# own code is not instrumented and would make the run several times longer than CI allows; the
# readers, the rig, the field, apply, projects and the studio's document are all covered here).
sanitize_suites=(test_core test_model test_io test_ply_mutations test_rig test_field test_field_finite test_apply
                 test_apply_bad_values test_project test_never_lost test_studio test_anim)
piece_sanitize() {
  configure_asan || return 1
  local fuzz_targets
  fuzz_targets=$(sed -n 's/^anamorph_fuzz(\([a-z_]*\).*/fuzz_\1/p' fuzz/CMakeLists.txt)
  cmake --build "$asan_build" -j "$jobs" --target "${sanitize_suites[@]}" never_lost_writer $fuzz_targets || return 1
  # The preset's environment: leaks count, UBSan halts (see CMakePresets.json).
  local status=0
  for t in "${sanitize_suites[@]}"; do
    local bin
    bin=$(find "$asan_build/tests" -name "$t" -type f -perm -u+x | head -1)
    [ -n "$bin" ] || { echo "ci-extras: $t was not built" >&2; status=1; continue; }
    echo "--- sanitize: $t"
    (cd "$(dirname "$bin")" &&
     ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1:check_initialization_order=1 \
     UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 "$bin" --gtest_brief=1) || status=1
  done
  return $status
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
