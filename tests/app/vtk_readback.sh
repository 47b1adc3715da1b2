#!/usr/bin/env bash
# The ParaView series a study writes (output.vtk) read back through VTK's own XML reader,
# the one ParaView uses, with every moment, ball, bond and data array where it should be.
set -euo pipefail
BIN="$1"; SRC="$2"; WORK="$3"
# Debian's python3 has python3-vtk9 (scripts/setup.sh); a python3 earlier on PATH may not.
PY=/usr/bin/python3; [ -x "$PY" ] || PY=python3
rm -rf "$WORK"; mkdir -p "$WORK"
sed -e 's/^realizations = 4/realizations = 1/' "$SRC/studies/tiny.toml" > "$WORK/tiny.toml"
printf '\n[output]\nvtk = true\nvtk_interval = 0.01\n' >> "$WORK/tiny.toml"
cd "$WORK"
"$BIN" -q run tiny.toml -j 1 -o tiny.h5 > /dev/null
"$BIN" -q field tiny.toml -n 1 -o field.h5 > /dev/null
"$PY" "$SRC/check_vtk.py" tiny-vtk field-p0.vtp
