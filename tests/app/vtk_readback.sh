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
