#!/usr/bin/env bash
# Configures and builds the package (libraries, nodelet, `ilc`, tests and benchmarks) into
# $ILC_BUILD_DIR (default: build/). Installs missing Debian packages first.
# Usage: scripts/build.sh [TARGET...]   (default: everything; e.g. `ilc` for the demo)
# ILC_WERROR=ON makes warnings errors (CI sets it); each run configures with its value (default
# OFF), so a build folder that CI configured does not keep -Werror for a later user build.
set -euo pipefail
source "$(dirname "$0")/env.sh"
"$ILC_ROOT/scripts/setup.sh"
cmake -S "$ILC_ROOT" -B "$ILC_BUILD_DIR" -DCMAKE_BUILD_TYPE=Release \
  -DILC_WERROR="${ILC_WERROR:-OFF}" >"$ILC_BUILD_DIR.cmake.log" 2>&1 ||
  { cat "$ILC_BUILD_DIR.cmake.log"; exit 1; }
if [[ $# -eq 0 ]]; then
  cmake --build "$ILC_BUILD_DIR" -j "$(ilc_jobs)"
else
  cmake --build "$ILC_BUILD_DIR" -j "$(ilc_jobs)" --target "$@"
fi
