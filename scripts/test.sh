#!/usr/bin/env bash
# The README's second command: installs what is missing, builds, runs the tests.
# RFTDEM_TEST_LABELS selects CTest labels (default: everything except the slow set).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
if [ -n "${RFTDEM_TEST_LABELS:-}" ]; then
  ctest --test-dir "${RFTDEM_BUILD_DIR:-build}" --output-on-failure -j 2 -L "$RFTDEM_TEST_LABELS"
else
  ctest --test-dir "${RFTDEM_BUILD_DIR:-build}" --output-on-failure -j 2 -LE slow
fi
