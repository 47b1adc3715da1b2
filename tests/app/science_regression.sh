#!/usr/bin/env bash
# Keeps the science from drifting: a small fixed study (the calibrated set, 1.0 mm, 4
# realizations, fixed seed) against the strengths stored in tests/app/expected/regression.json.
#
# Tolerances, from the measured round-off scatter of this model: a crush's failure path
# branches under perturbations at round-off level (another compiler, CPU or summation order).
# The paired time-step study (studies/cost_time_step.toml: 12 fields at safety 0.8 against
# 0.5) measured a single-crush log-ratio sd of 3.5 % with the largest change 10.6 %; this
# study's first 24 fields crushed with the carry of tangential vectors in two arithmetically
# different but exact forms gave a log-ratio sd of 4.7 %, the largest change 13.1 %, and a
# mean ratio of 0.997 [0.977, 1.017]. So each strength must lie within 20 % (4 sd of 4.7 %)
# of its stored value and their mean within 7 % (the sd of a mean of 4 is 2.4 %: 3 sd). The
# field statistics depend on no such branching and must agree to 1e-9. A change that moves
# the physics by more than this fails here.
set -euo pipefail
BIN="$1"; SRC="$2"; WORK="$3"
PY=/usr/bin/python3; [ -x "$PY" ] || PY=python3
rm -rf "$WORK"; mkdir -p "$WORK"
"$BIN" -q run "$SRC/studies/regression.toml" -o "$WORK/regression.h5" > "$WORK/run.txt"
"$PY" - "$WORK/regression.h5" "$SRC/expected/regression.json" <<'PY'
import json, sys
import h5py
import numpy as np
with h5py.File(sys.argv[1], "r") as f:
    r = f["realizations"]
    got = r["crushing_strength_mpa"][:]
    failed = r["failed_by_drop"][:]
    field = r["field_mean"][:]
exp = json.load(open(sys.argv[2]))
want = np.array(exp["crushing_strength_mpa"])
assert list(failed) == exp["failed_by_drop"], (failed, exp["failed_by_drop"])
assert np.allclose(field, exp["field_mean"], rtol=1e-9, atol=0), (field, exp["field_mean"])
single = np.abs(got / want - 1)
mean = abs(got.mean() / want.mean() - 1)
print("strengths", np.round(got, 2), "expected", np.round(want, 2))
print(f"largest single change {100 * single.max():.1f} % (limit 20 %), mean {100 * mean:.1f} % (limit 7 %)")
assert single.max() <= 0.20, "a strength moved beyond the round-off scatter"
assert mean <= 0.07, "the mean strength moved beyond the round-off scatter"
PY
