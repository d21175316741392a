#!/usr/bin/env bash
# clang-tidy (the repo's .clang-tidy: bugprone-*, naming) over the .cpp files changed since
# .ci/lint-base, or over the files given; a changed header brings in the source file of the same name
# (include/anamorph/M/X.h → src/M/X.cpp), and its findings are reported through the sources that
# include it. Needs a configured build's compile_commands.json: build/ (scripts/build.sh), or the
# folder in ANAMORPH_TIDY_BUILD. Exits non-zero on any finding.
#   scripts/check-tidy.sh [--all] [FILE...]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
build=${ANAMORPH_TIDY_BUILD:-$root/build}
db="$build/compile_commands.json"
if [ ! -f "$db" ]; then
  echo "check-tidy: no $db; configure a build first (scripts/build.sh) or set ANAMORPH_TIDY_BUILD" >&2
  exit 1
fi
all=""
files=()
for a in "$@"; do
  case "$a" in
    --all) all="--all" ;;
    *) files+=("$a") ;;
  esac
done
if [ ${#files[@]} -eq 0 ]; then
  mapfile -t files < <(bash scripts/lint-files.sh $all)
fi
sources=()
for f in "${files[@]}"; do
  case "$f" in
    include/anamorph/*.h) f="src/${f#include/anamorph/}"; f="${f%.h}.cpp" ;;
    *.h) f="${f%.h}.cpp" ;;
  esac
  [ -f "$f" ] && sources+=("$f")
done
if [ ${#sources[@]} -gt 0 ]; then
  mapfile -t sources < <(printf '%s\n' "${sources[@]}" | sort -u)
fi
# Only files the build compiles can be checked (a fuzz/ file needs a build with ANAMORPH_BUILD_FUZZ).
checked=() skipped=()
for f in "${sources[@]}"; do
  if grep -q "\"file\": \"$root/$f\"" "$db"; then checked+=("$f"); else skipped+=("$f"); fi
done
[ ${#skipped[@]} -eq 0 ] || echo "check-tidy: not in $db, not checked: ${skipped[*]}"
if [ ${#checked[@]} -eq 0 ]; then
  echo "check-tidy: no compiled C++ files changed since the lint base"
  exit 0
fi
echo "check-tidy: ${#checked[@]} files"
# -Wno-unknown-warning-option: the database holds GCC's flags (-Wno-restrict), which clang does not know.
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if printf '%s\n' "${checked[@]}" |
   xargs -P "${ANAMORPH_JOBS:-$(nproc)}" -n 4 clang-tidy -p "$build" --quiet \
     --extra-arg=-Wno-unknown-warning-option >"$log" 2>&1; then
  echo "check-tidy: clean"
else
  grep -E "(warning|error):" "$log" | sort -u | head -n 200
  echo "check-tidy: findings above (.clang-tidy; fix them or, for a false positive, NOLINT(check) with the reason)"
  exit 1
fi
