#!/usr/bin/env bash
# Same seed, same results: 1 thread, 2 threads, 2 MPI ranks and 3 ranks of 2 threads each (more
# workers than crushes: the ranks take crushes from one shared counter as they free up, and
# some find none) give bit-identical records.
set -euo pipefail
BIN="$1"; SRC="$2"; WORK="$3"
# Debian's python3 has h5py (scripts/setup.sh); a python3 earlier on PATH may not.
PY=/usr/bin/python3; [ -x "$PY" ] || PY=python3
rm -rf "$WORK"; mkdir -p "$WORK"; cp "$SRC/studies/tiny.toml" "$WORK/"
cd "$WORK"
"$BIN" -q run tiny.toml -j 1 -o t1.h5 > /dev/null
"$BIN" -q run tiny.toml -j 2 -o t2.h5 > /dev/null
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mpirun --oversubscribe -np 2 "$BIN" -q run tiny.toml -o m2.h5 > /dev/null
mpirun --oversubscribe -np 3 "$BIN" -q run tiny.toml -j 2 -o m3.h5 > /dev/null
"$PY" "$SRC/compare_results.py" t1.h5 t2.h5 m2.h5 m3.h5
