#!/usr/bin/env bash
# Kill a run (SIGKILL) after its first realization is stored, run it again: the finished
# realizations are kept, none is repeated or lost, and the result equals an uninterrupted run.
set -euo pipefail
BIN="$1"; SRC="$2"; WORK="$3"
# Debian's python3 has h5py (scripts/setup.sh); a python3 earlier on PATH may not.
PY=/usr/bin/python3; [ -x "$PY" ] || PY=python3
rm -rf "$WORK"; mkdir -p "$WORK"; cp "$SRC/studies/tiny.toml" "$WORK/"
cd "$WORK"
"$BIN" -q run tiny.toml -j 1 -o whole.h5 > /dev/null
"$BIN" run tiny.toml -j 1 -o killed.h5 > log1.txt 2>&1 &
pid=$!
# wait until the first realization is durable (the progress line says [1/4])
for _ in $(seq 1 600); do
  if grep -q "\[1/4\]" log1.txt 2>/dev/null; then break; fi
  sleep 0.1
done
kill -9 $pid || true
wait $pid 2>/dev/null || true
"$PY" - <<'PY'
import h5py
# A writer killed while appending leaves the file marked open for writing: HDF5 (and h5py)
# then read it as a SWMR reader, which sees its last completed append.
with h5py.File("killed.h5", "r", swmr=True) as f:
    n = int(f["realizations"].attrs["count"])
    assert 1 <= n < 4, f"killed file holds {n} realizations"
    assert f["realizations/crushing_strength_mpa"].shape[0] >= n
    print(f"after SIGKILL: {n} realization(s) stored, file readable")
PY
"$BIN" run tiny.toml -j 1 -o killed.h5 > log2.txt
grep -q "already in" log2.txt || { echo "second run did not resume"; cat log2.txt; exit 1; }
"$PY" "$SRC/compare_results.py" whole.h5 killed.h5
# A rerun of the finished study runs nothing and keeps the error record: the field's error
# estimates and the run times survive, and the total time grows by the rerun's.
"$PY" - <<'PY' > before_rerun.txt
import h5py
with h5py.File("whole.h5", "r") as f:
    print(f["summary/metrics/field.mean_variance_error"][0], f["summary"].attrs["run.total_wall_seconds"])
PY
"$BIN" -q run tiny.toml -j 1 -o whole.h5 > /dev/null
"$PY" - <<'PY'
import h5py, math
before = open("before_rerun.txt").read().split()
with h5py.File("whole.h5", "r") as f:
    err = f["summary/metrics/field.mean_variance_error"][0]
    total = f["summary"].attrs["run.total_wall_seconds"]
    assert math.isfinite(err) and err == float(before[0]), f"field error lost: {err} vs {before[0]}"
    assert total >= float(before[1]), f"total wall time shrank: {total} < {before[1]}"
    print(f"rerun kept the field error {err:.2e} and the total time {total:.1f} s")
PY
# A changed study with the same output path is refused, and the file is left as it was.
cp killed.h5 before.h5
sed -i 's/cov = 0.5/cov = 0.4/' tiny.toml
if "$BIN" -q run tiny.toml -o killed.h5 2> err.txt; then echo "changed study accepted"; exit 1; fi
grep -q "different study" err.txt || { cat err.txt; exit 1; }
cmp killed.h5 before.h5
echo "changed study refused, file unchanged"
