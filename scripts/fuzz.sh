#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan, fuzz/) and runs each for SECONDS (default 60) on
# its seeds (fuzz/corpus/<target>/) and past findings (fuzz/regressions/<target>/, inputs that once
# crashed, hung or leaked: each run replays them first). New inputs go to <build>/fuzz-corpus/<target>/ (kept between runs,
# so later runs start where earlier ones stopped), never into the repository. A crash, a sanitizer
# report, an input that runs past the timeout (a hang) or past the memory limit is a finding: its input
# is saved as fuzz-findings/<target>/{crash,timeout,oom,leak}-<sha1>, and the script exits non-zero
# once every target has run. Reproduce one with: <build>/fuzz/fuzz_<target> FILE
#   scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]     (targets: see the list below)
#   scripts/fuzz.sh --make-corpus                        (rewrite the generated seeds, fuzz/make_corpus.cpp)
# Environment: ANAMORPH_FUZZ_BUILD (default build-fuzz/; an existing build configured with
# ANAMORPH_BUILD_FUZZ=ON is used as it is), ANAMORPH_FUZZ_FINDINGS (default fuzz-findings/),
# ANAMORPH_FUZZ_SEEDS (default fuzz/corpus/), ANAMORPH_FUZZ_SEED (libFuzzer's -seed, default 0:
# random; CI fixes it so that a finding replays), ANAMORPH_FUZZ_TIMEOUT (seconds per input, default 10), ANAMORPH_FUZZ_RSS_MB (default 2048).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
all_targets=(splat_ply splat_dotsplat splat_spz splat_gltf splat_sog splat_ksplat compressed_ply mesh ply_elements rig project handle_script image camera_path gltf_skin)
build=${ANAMORPH_FUZZ_BUILD:-$root/build-fuzz}
findings=${ANAMORPH_FUZZ_FINDINGS:-$root/fuzz-findings}
seeds=${ANAMORPH_FUZZ_SEEDS:-$root/fuzz/corpus}
timeout=${ANAMORPH_FUZZ_TIMEOUT:-10}
rss_mb=${ANAMORPH_FUZZ_RSS_MB:-2048}
jobs=${ANAMORPH_JOBS:-$(nproc)}

make_corpus=""
if [ "${1:-}" = "--make-corpus" ]; then
  make_corpus=1
  shift
fi
seconds=${1:-60}
[ $# -gt 0 ] && shift
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=("${all_targets[@]}")
for t in "${targets[@]}"; do
  [[ " ${all_targets[*]} " == *" $t "* ]] || { echo "fuzz: unknown target '$t' (known: ${all_targets[*]})" >&2; exit 2; }
done

if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang -DANAMORPH_BUILD_FUZZ=ON -DANAMORPH_X86_SIMD=OFF \
    -DANAMORPH_BUILD_TESTS=OFF -DANAMORPH_BUILD_BENCH=OFF -DANAMORPH_BUILD_STUDIO=OFF
elif ! grep -q '^ANAMORPH_BUILD_FUZZ:BOOL=ON' "$build/CMakeCache.txt"; then
  echo "fuzz: $build is not configured with -DANAMORPH_BUILD_FUZZ=ON" >&2
  exit 2
fi

if [ -n "$make_corpus" ]; then
  cmake --build "$build" -j "$jobs" --target fuzz_make_corpus
  "$build/fuzz/fuzz_make_corpus" "$seeds" "$root/../shared/data"
  exit 0
fi
cmake --build "$build" -j "$jobs" --target "${targets[@]/#/fuzz_}"

# UBSan findings abort (the build does not recover); leaks count (LeakSanitizer).
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
# Leaks inside assimp are not ours to fix (fuzz/lsan.supp says which); everything else still counts.
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$root/fuzz/lsan.supp}
failed=()
for t in "${targets[@]}"; do
  work="$build/fuzz-corpus/$t"
  out="$findings/$t"
  mkdir -p "$work" "$out"
  log="$build/fuzz-$t.log"
  echo "fuzz: $t for ${seconds}s (log: $log)"
  dirs=("$work" "$seeds/$t")
  [ -d "$root/fuzz/regressions/$t" ] && dirs+=("$root/fuzz/regressions/$t")
  rc=0
  "$build/fuzz/fuzz_$t" -max_total_time="$seconds" -timeout="$timeout" -rss_limit_mb="$rss_mb" \
    -seed="${ANAMORPH_FUZZ_SEED:-0}" -artifact_prefix="$out/" -print_final_stats=1 "${dirs[@]}" >"$log" 2>&1 || rc=$?
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || true)
  if [ "$rc" -ne 0 ]; then
    failed+=("$t")
    echo "fuzz: $t FOUND a problem (exit $rc) after ${runs:-?} runs; input in $out/:"
    ls "$out" | sed 's/^/  /'
    grep -E "ERROR: |SUMMARY: |runtime error|fuzz $t:|ALARM|out-of-memory" "$log" | head -n 8 | sed 's/^/  /'
  else
    echo "fuzz: $t ok, ${runs:-?} runs"
    rmdir "$out" 2>/dev/null || true
  fi
done
if [ ${#failed[@]} -ne 0 ]; then
  echo "fuzz: findings in ${failed[*]} (saved under $findings/)"
  exit 1
fi
echo "fuzz: no findings in ${targets[*]}"
