#!/usr/bin/env bash
# Configures (once) and builds rftdem in ./build (Release), incrementally, with 2 jobs.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR="${RFTDEM_BUILD_DIR:-build}"
if [ ! -f "$BUILD_DIR/CMakeCache.txt" ]; then
  cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE="${RFTDEM_BUILD_TYPE:-Release}" ${RFTDEM_CMAKE_ARGS:-}
fi
cmake --build "$BUILD_DIR" -j "${RFTDEM_JOBS:-2}"
