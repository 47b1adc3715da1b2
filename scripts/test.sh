#!/usr/bin/env bash
# The README's second command: installs what is missing, builds, runs the tests.
# All labels by default (fast, slow, mpi); RFTDEM_TEST_LABELS=fast for the quick set.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
if [ -n "${RFTDEM_TEST_LABELS:-}" ]; then
  ctest --test-dir "${RFTDEM_BUILD_DIR:-build}" --output-on-failure -j 2 -L "$RFTDEM_TEST_LABELS"
else
  ctest --test-dir "${RFTDEM_BUILD_DIR:-build}" --output-on-failure -j 2
fi
