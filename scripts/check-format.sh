#!/usr/bin/env bash
# Format check: clang-format (the repo's .clang-format) over the C++ files changed since .ci/lint-base
# (scripts/lint-files.sh), or over the files given. Exits non-zero and lists the files that differ.
#   scripts/check-format.sh [--all] [--fix] [FILE...]
#   --all  every tracked C++ file;  --fix  format the files in place instead of checking them
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
all="" fix=""
files=()
for a in "$@"; do
  case "$a" in
    --all) all="--all" ;;
    --fix) fix=1 ;;
    *) files+=("$a") ;;
  esac
done
if [ ${#files[@]} -eq 0 ]; then
  mapfile -t files < <(bash scripts/lint-files.sh $all)
fi
if [ ${#files[@]} -eq 0 ]; then
  echo "check-format: no C++ files changed since the lint base"
  exit 0
fi
if [ -n "$fix" ]; then
  clang-format -i "${files[@]}"
  echo "check-format: formatted ${#files[@]} files"
  exit 0
fi
bad=()
for f in "${files[@]}"; do
  clang-format --dry-run -Werror "$f" >/dev/null 2>&1 || bad+=("$f")
done
if [ ${#bad[@]} -ne 0 ]; then
  echo "check-format: ${#bad[@]} of ${#files[@]} files are not formatted (scripts/check-format.sh --fix FILE...):"
  printf '  %s\n' "${bad[@]}"
  clang-format --dry-run "${bad[0]}" 2>&1 | head -n 20 || true
  exit 1
fi
echo "check-format: ${#files[@]} files formatted"
