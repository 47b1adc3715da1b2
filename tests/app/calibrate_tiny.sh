#!/usr/bin/env bash
# `rftdem calibrate` end to end on the 700-ball particle, in a folder where nothing exists yet:
# the evaluations' folder is made, the calibrated study is written and loads, its header says
# how it was made, its seed is fresh, and the similarity scaled every modulus and strength by one
# factor s and the plate speed by sqrt(s).
set -euo pipefail
BIN="$1"; SRC="$2"; WORK="$3"
PY=/usr/bin/python3; [ -x "$PY" ] || PY=python3
rm -rf "$WORK"; mkdir -p "$WORK"
cp "$SRC/studies/tiny.toml" "$WORK/"
cp -r "$SRC/studies/cache" "$WORK/"
cat > "$WORK/cal.toml" <<'TOML'
[study]
base = "tiny.toml"
seed = 11
[monte_carlo]
realizations = 6
[calibration]
target_strength_mpa = 20.0
target_weibull_modulus = 3.0
parameters = ["field.cov"]
lower = [0.05]
upper = [2.0]
stage_realizations = [6]
max_evaluations = 2
tolerance = 0.99
validation_realizations = 4
TOML
cd "$WORK"
# exit 1 is a validation of 4 crushes that cannot show the targets inside its intervals
code=0; "$BIN" -q calibrate cal.toml -j 1 > calibrate.txt 2>&1 || code=$?
[ "$code" = 0 ] || [ "$code" = 1 ] || { cat calibrate.txt; echo "calibrate exited $code"; exit 1; }
[ -f cal-calibration/history.csv ] && [ -f cal-calibration/calibration.h5 ] ||
  { echo "no history in cal-calibration/"; ls -R; exit 1; }
"$BIN" -q check cal-calibrated.toml > checked.toml
grep -q "^# Calibrated parameter set, written by \`rftdem calibrate cal.toml\`" cal-calibrated.toml
grep -q "fresh seeds (seed 1000014, N = 4)" cal-calibrated.toml  # 11 + 1000003
"$PY" - cal-calibrated.toml <<'PY'
import math, sys, tomllib
s = tomllib.load(open(sys.argv[1], "rb"))
# the similarity (README "Calibrating"): one factor on every modulus and strength, sqrt on speed
factors = [s["contact"]["modulus_pa"] / 2e9, s["bond"]["modulus_pa"] / 7e8,
           s["bond"]["tensile_strength_pa"] / 4.5e7, s["bond"]["cohesion_pa"] / 4.5e7]
scale = factors[0]
assert all(abs(f / scale - 1) < 1e-12 for f in factors), factors
v = s["loading"]["plate_velocity_m_per_s"] / 0.2
assert abs(v / math.sqrt(scale) - 1) < 1e-12, (v, scale)
assert s["study"]["seed"] == 1000014 and s["monte_carlo"]["realizations"] == 4, s["study"]
print(f"calibrated: s = {scale:.4f}, plate speed x {v:.4f}")
PY
