#!/usr/bin/env bash
# The README's first command: installs what is missing, builds, runs studies/quick.toml.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
exec ./build/app/rftdem run studies/quick.toml "$@"
