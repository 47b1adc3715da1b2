#!/usr/bin/env bash
# The ParaView series a study writes (output.vtk) read back through VTK's own XML reader,
# the one ParaView uses, with every moment, ball, bond and data array where it should be.
set -euo pipefail
BIN="$1"; SRC="$2"; WORK="$3"
# Debian's python3 has python3-vtk9 (scripts/setup.sh); a python3 earlier on PATH may not.
PY=/usr/bin/python3; [ -x "$PY" ] || PY=python3
rm -rf "$WORK"; mkdir -p "$WORK"
sed -e 's/^realizations = 4/realizations = 3/' "$SRC/studies/tiny.toml" > "$WORK/tiny.toml"
# realizations 0 and 2 of the cell, chosen by index (1 is not written)
printf '\n[output]\nvtk = true\nvtk_interval = 0.01\nvtk_realizations = [0, 2]\n' >> "$WORK/tiny.toml"
cd "$WORK"
"$BIN" -q run tiny.toml -j 1 -o tiny.h5 > /dev/null
"$BIN" -q field tiny.toml -n 1 -o field.h5 > /dev/null
[ -f tiny-vtk/cell000/balls.pvd ] && [ -f tiny-vtk/cell000-r2/balls.pvd ] && [ ! -e tiny-vtk/cell000-r1 ] ||
  { echo "the chosen realizations (0, 2) were not the ones written:"; ls tiny-vtk; exit 1; }
"$PY" "$SRC/check_vtk.py" tiny-vtk field-p0.vtp

# output.vtk_select = "failures": a series for every crush that failed, none for the others.
# Stopped at 0.2 % of d (before any failure) nothing is left; run to the end, each realization
# that failed has its folder and no other does.
"$BIN" -q run tiny.toml -j 1 -o short.h5 --set output.vtk_select=failures \
  --set loading.max_displacement_ratio=0.002 --set output.vtk_dir=short-vtk > /dev/null || true
if [ -e short-vtk ] && [ -n "$(ls -A short-vtk)" ]; then
  echo "vtk_select = failures left series of crushes that did not fail:"; ls short-vtk; exit 1
fi
"$BIN" -q run tiny.toml -j 1 -o failures.h5 --set output.vtk_select=failures \
  --set output.vtk_dir=failures-vtk > /dev/null
"$BIN" report failures.h5 --format csv --rows realizations > failures.csv
"$PY" - <<'PY'
import csv, os
rows = list(csv.DictReader(open("failures.csv")))
want = {("cell%03d" % int(r["sweep_point"])) + ("" if r["realization"] == "0" else "-r" + r["realization"])
        for r in rows if r["failed_by_drop"] in ("1", "true", "True")}
have = set(os.listdir("failures-vtk"))
assert want, "no realization failed: the test needs failures"
assert have == want, f"series written {sorted(have)}, failures {sorted(want)}"
print(f"vtk_select = failures: {len(have)} series, one per failed crush")
PY
