#!/usr/bin/env bash
# `rftdem report --format json|csv` on a small run (set from the command line with --set):
# the numbers are checked against the realizations themselves by an independent computation.
set -euo pipefail
BIN="$1"; SRC="$2"; WORK="$3"
PY=/usr/bin/python3; [ -x "$PY" ] || PY=python3
rm -rf "$WORK"; mkdir -p "$WORK"; cp "$SRC/studies/tiny.toml" "$WORK/"
cd "$WORK"
# Four realizations, then the same study extended to six: the four are kept, two are run.
"$BIN" -q run tiny.toml -j 2 --set field.cov=0.6 -o six.h5 > /dev/null
"$BIN" run tiny.toml -j 2 --set monte_carlo.realizations=6 --set field.cov=0.6 -o six.h5 > extend.txt
grep -q "4 already in" extend.txt || { echo "the extended run did not resume the 4"; cat extend.txt; exit 1; }
# A changed key other than the number of realizations is still another study.
set +e
"$BIN" run tiny.toml --set monte_carlo.realizations=6 --set field.cov=0.5 -o six.h5 > other.txt 2>&1
code=$?
set -e
[ "$code" = 2 ] && grep -q "different study" other.txt || { echo "a changed study was not refused ($code)"; cat other.txt; exit 1; }
"$BIN" report six.h5 --format json > report.json
"$BIN" report six.h5 --format csv > cells.csv
"$BIN" report six.h5 --format csv --rows realizations > realizations.csv
"$BIN" report six.h5 --format csv --rows breaks > breaks.csv
"$BIN" report six.h5 > report.txt
grep -q "crack record" report.txt || { echo "report prints no crack record"; cat report.txt; exit 1; }
"$PY" "$SRC/check_report.py" report.json cells.csv realizations.csv breaks.csv
# Every summary coordinate and metric says its unit and what it is.
"$PY" - <<'PY'
import h5py
with h5py.File("six.h5", "r") as f:
    n = 0
    for group in ("summary/coordinates", "summary/metrics"):
        for name, d in f[group].items():
            unit, text = d.attrs["unit"], d.attrs["description"]
            unit = unit.decode() if isinstance(unit, bytes) else unit
            assert unit and text, f"{group}/{name}: unit {unit!r}, description {text!r}"
            n += 1
    assert f["summary/metrics/dem.mean_wall_seconds"].attrs["unit"] in ("s", b"s")
    assert f["summary/coordinates/diameter_mm"].attrs["unit"] in ("mm", b"mm")
    print(f"{n} summary columns, each with a unit and a description")
PY
# A bad override is an input error: exit 2, the assignment named, nothing run.
set +e
"$BIN" run tiny.toml --set field.cov=-1 -o never.h5 > bad.txt 2>&1
code=$?
set -e
[ "$code" = 2 ] || { echo "a bad --set exited $code, expected 2"; cat bad.txt; exit 1; }
grep -q -- "--set field.cov=-1" bad.txt || { echo "the message does not name the override"; cat bad.txt; exit 1; }
[ ! -e never.h5 ] || { echo "a refused run left never.h5"; exit 1; }
echo "report formats: ok"
