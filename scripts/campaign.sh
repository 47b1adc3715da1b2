#!/usr/bin/env bash
# The campaign (docs/model.md 7): the calibration's validation, the size effect, the COV and SOF
# sweeps at the calibrated set, and the field statistics, into results/; then the tables and
# figures of results/README.md. Resumable: every study keeps each finished crush, so after a
# kill the same command goes on where it stopped (a finished study costs a second). Stop it with
# Ctrl-C or SIGTERM rather than SIGKILL: the run in progress then adds its wall time to its
# file's total, so the campaign's cost over several invocations stays complete.
#
#   bash scripts/campaign.sh            (RFTDEM_THREADS=N to set the worker threads,
#                                        RFTDEM_BIN=path a binary to use instead of ./build's)
#   bash scripts/campaign.sh --fast     the three studies alone, every ball's moment of inertia
#                                       times 1.5, into results/fast/ (docs/accuracy.md:
#                                       about 1.2x fewer steps, sigma within about 2 %)
set -euo pipefail
cd "$(dirname "$0")/.."
FAST=0
case "${1:-}" in
  "") ;;
  --fast) FAST=1 ;;
  *) echo "campaign.sh: unknown argument '$1' (the only option is --fast)" >&2; exit 2 ;;
esac
# RFTDEM_BIN: a binary of its own (a copy), so that rebuilding ./build while the campaign runs
# does not change the program under it; without it, the campaign sets up and builds ./build.
if [ -n "${RFTDEM_BIN:-}" ]; then
  BIN="$RFTDEM_BIN"
else
  bash scripts/setup.sh
  bash scripts/build.sh
  BIN=build/app/rftdem
fi
THREADS=(); [ -n "${RFTDEM_THREADS:-}" ] && THREADS=(-j "$RFTDEM_THREADS")
start=$(date +%s)
OUT=results
SET=()
if [ "$FAST" = 1 ]; then
  OUT=results/fast
  SET=(--set motion.rotational_inertia_scale=1.5)
fi
mkdir -p "$OUT"
# The validation run of the calibration (60 fresh seeds): the calibrated study itself.
[ "$FAST" = 1 ] || "$BIN" run studies/calibrated.toml "${THREADS[@]}" -o results/validation.h5
for s in size_effect cov_sweep sof_sweep; do
  # the SOF sweep's SOF 1 mm cells are the COV sweep's COV 0.3 cells written just before
  REUSE=(); [ "$s" = sof_sweep ] && REUSE=(--set "study.reuse=[\"../$OUT/cov_sweep.h5\"]")
  "$BIN" run "studies/$s.toml" "${THREADS[@]}" -o "$OUT/$s.h5" "${SET[@]}" "${REUSE[@]}"
done
if [ "$FAST" = 1 ]; then
  echo "campaign --fast: $(( $(date +%s) - start )) s of wall time in this invocation"
  exit 0
fi
# The field statistics per size (30 draws per SOF): the table is kept, the 35 MB of draws
# behind it are not committed (17 s to make again).
"$BIN" -q field studies/field_statistics.toml -n 30 --no-vtk -o results/field_statistics.h5 \
  > results/field_statistics.txt
/usr/bin/python3 scripts/campaign_report.py results
echo "campaign: $(( $(date +%s) - start )) s of wall time in this invocation"
