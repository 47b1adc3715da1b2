#!/usr/bin/env bash
# The campaign (docs/model.md 7): the calibration's validation, the size effect, the COV and SOF
# sweeps at the calibrated set, and the field statistics, into results/; then the tables and
# figures of results/README.md. Resumable: every study keeps each finished crush, so after a
# kill the same command goes on where it stopped (a finished study costs a second). Stop it with
# Ctrl-C or SIGTERM rather than SIGKILL: the run in progress then adds its wall time to its
# file's total, so the campaign's cost over several invocations stays complete.
#
#   bash scripts/campaign.sh            (RFTDEM_THREADS=N to set the worker threads)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
BIN=build/app/rftdem
THREADS=(); [ -n "${RFTDEM_THREADS:-}" ] && THREADS=(-j "$RFTDEM_THREADS")
mkdir -p results
start=$(date +%s)
# The validation run of the calibration (60 fresh seeds): the calibrated study itself.
"$BIN" run studies/calibrated.toml "${THREADS[@]}" -o results/validation.h5
for s in size_effect cov_sweep sof_sweep; do
  "$BIN" run "studies/$s.toml" "${THREADS[@]}"   # each writes results/<study>.h5
done
# The field statistics per size (30 draws per SOF): the table is kept, the 35 MB of draws
# behind it are not committed (17 s to make again).
"$BIN" -q field studies/field_statistics.toml -n 30 --no-vtk -o results/field_statistics.h5 \
  > results/field_statistics.txt
/usr/bin/python3 scripts/campaign_report.py results
echo "campaign: $(( $(date +%s) - start )) s of wall time in this invocation"
