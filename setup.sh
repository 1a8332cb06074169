#!/usr/bin/env bash
# Installs kneeopt's Debian dependencies (if missing) and builds it in
# ./build.  Safe to run again: it only installs what is missing and
# rebuilds what changed.
# Usage: ./setup.sh [--sanitizers] [--mpi] [--browser] [extra cmake -D options]
#   --sanitizers  also installs what the sanitizer and fuzz builds need
#                 (clang, libomp with archer, clang's sanitizer runtimes
#                 and libFuzzer; see README "Sanitizers and fuzzing")
#   --mpi         also installs Open MPI (libopenmpi-dev, openmpi-bin) and
#                 builds the MPI build into ./build-mpi
#                 (-DKNEEOPT_WITH_MPI=ON; docs/mpi.md); ./build stays
#                 without MPI
#   --browser     also installs what the report's browser test needs:
#                 Debian's chromium, node and npm (unless node and npm are
#                 already there), and tests/browser's pinned npm packages
#                 (npm ci: playwright-core, which downloads no browser)
set -euo pipefail
cd "$(dirname "$0")"

PACKAGES="gcc make cmake pkg-config libyaml-dev libcmocka-dev libcminpack-dev
  libnlopt-dev coinor-libipopt-dev zlib1g-dev libexpat1-dev libmatio-dev"
MPI=0
BROWSER=0
while [ $# -gt 0 ]; do
  case "$1" in
    --sanitizers) PACKAGES="$PACKAGES clang libomp-dev libclang-rt-dev" ;;
    --mpi) PACKAGES="$PACKAGES libopenmpi-dev openmpi-bin"; MPI=1 ;;
    --browser)
      BROWSER=1
      PACKAGES="$PACKAGES chromium"
      # node and npm: Debian's, unless a node with npm is installed already
      command -v node >/dev/null && command -v npm >/dev/null \
        || PACKAGES="$PACKAGES nodejs npm" ;;
    *) break ;;
  esac
  shift
done

missing=""
for p in $PACKAGES; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" \
    || missing="$missing $p"
done
if [ -n "$missing" ]; then
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  echo "setup: installing$missing" >&2
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing
fi

cmake -S . -B build -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build build -j"$(nproc)"
if [ "$MPI" = 1 ]; then
  cmake -S . -B build-mpi -DCMAKE_BUILD_TYPE=Release -DKNEEOPT_WITH_MPI=ON "$@" >/dev/null
  cmake --build build-mpi -j"$(nproc)"
fi
if [ "$BROWSER" = 1 ]; then
  (cd tests/browser && npm ci --no-audit --no-fund --loglevel=error)
fi
