#!/usr/bin/env bash
# Prints the C++ files (.cpp, .h) that the format and tidy checks look at, one per line, relative to
# the repository root: with --all every tracked one; else those changed (added, modified, renamed;
# committed or not, and untracked ones) since the commit in .ci/lint-base.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
if [ "${1:-}" = "--all" ]; then
  git ls-files -- '*.cpp' '*.h'
  exit 0
fi
base=$(grep -v '^\s*#' .ci/lint-base | grep -v '^\s*$' | head -n 1)
if ! git cat-file -e "${base}^{commit}" 2>/dev/null; then
  echo "lint-files: the lint base '$base' (.ci/lint-base) is not in this clone's history;" \
       "fetch it (a shallow clone?) or move the base" >&2
  exit 1
fi
{
  git diff --name-only --diff-filter=ACMR "$base" -- '*.cpp' '*.h'
  git ls-files --others --exclude-standard -- '*.cpp' '*.h'
} | sort -u
