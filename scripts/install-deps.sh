#!/usr/bin/env bash
# Installs the Debian packages that are not installed yet: scripts/packages.txt (what the demo needs:
# the compiler and the libraries of the library and the command line), and with --test also
# scripts/packages-test.txt (the tests, the studio, Python, CI's checks, the web player's browser test)
# and the web player's pinned npm packages. Needs root (or sudo); does nothing when all is there.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
lists=("$here/packages.txt")
with_tests=0
if [ "${1:-}" = "--test" ]; then
  lists+=("$here/packages-test.txt")
  with_tests=1
fi
mapfile -t wanted < <(cat "${lists[@]}" | grep -v '^\s*#' | grep -v '^\s*$')
sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
# The web player's pinned npm packages (web/package-lock.json): three.js, Spark, playwright-core and
# the glTF validator; for the tests (export-web copies the player from them too). Skipped when they are
# installed already.
npm_ci() {
  local web="$here/../web"
  [ -f "$web/package-lock.json" ] || return 0
  if ! command -v npm >/dev/null; then  # Debian's npm (not in the lists: NodeSource's nodejs has its own)
    echo "install-deps: installing npm"
    $sudo apt-get install -y -qq --no-install-recommends npm
  fi
  if [ ! -f "$web/node_modules/.package-lock.json" ] || [ "$web/package-lock.json" -nt "$web/node_modules/.package-lock.json" ]; then
    echo "install-deps: npm ci in web/"
    (cd "$web" && npm ci --no-audit --no-fund)
  fi
}
missing=()
for p in "${wanted[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#wanted[@]} packages present"
else
  if [ -n "$sudo" ] && ! command -v sudo >/dev/null; then
    echo "install-deps: run as root (missing: ${missing[*]})" >&2
    exit 1
  fi
  echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
if [ "$with_tests" -eq 1 ]; then npm_ci; fi
