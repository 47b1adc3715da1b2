#!/usr/bin/env bash
# python/scripts/mapping_sof.py, the comparison of field mappings, end to end on two tiny studies over
# the same fields (the default mapping and one field on all four properties, two SOFs, two
# sizes). Its paired slope b must be the study's own (the runner's size_effect.paired_slope,
# computed in C++ from the same crushes) to the 3 decimals it prints, and its half-width the
# runner's to 1 % (the script interpolates Student's t from a table: 2.36 against 2.365 at 7
# degrees of freedom). Against itself a file gives a strength ratio and an m ratio of exactly
# 1 and a slope difference of exactly 0: the same crushes, pair by pair.
# The summary says whose field the recorded statistics describe when they are not the
# strengths' (independent fields with a random modulus).
set -euo pipefail
BIN="$1"; SRC="$2"; WORK="$3"; ROOT="$SRC/../.."
PY=/usr/bin/python3; [ -x "$PY" ] || PY=python3
rm -rf "$WORK"; mkdir -p "$WORK"; cp "$SRC/studies/tiny.toml" "$WORK/"
cd "$WORK"
cat > strengths.toml <<'TOML'
[study]
base = "tiny.toml"
[specimen]
diameters_mm = [0.3, 0.4]
[monte_carlo]
realizations = 8
[[sweep]]
key = "field.sof_m"
values = [1e-4, 4e-4]
TOML
printf '[study]\nbase = "strengths.toml"\n[field]\nproperties = ["modulus", "tensile_strength", "cohesion", "friction_angle"]\n' > shared.toml
"$BIN" -q run strengths.toml -j 2 > /dev/null
"$BIN" -q run shared.toml -j 2 > /dev/null
# With a field of its own per property the recorded field statistics are the first random
# property's, here the modulus field: the summary must say so, and only there.
printf '[study]\nbase = "shared.toml"\n[field]\nindependent = true\n' > independent.toml
"$BIN" -q run independent.toml -j 2 > /dev/null
for f in strengths shared independent; do "$BIN" report $f.h5 > $f.txt; done
[ "$(grep -c 'statistics .* describe the modulus field' independent.txt)" = 4 ] || { echo "no modulus-field note per cell"; cat independent.txt; exit 1; }
! grep -q "describe the modulus field" strengths.txt shared.txt || { echo "a modulus-field note where the field is shared"; exit 1; }
export RFTDEM_BIN="$BIN"  # this build's binary, not the one beside the sources
"$PY" "$ROOT/python/scripts/mapping_sof.py" strengths.h5 shared.h5 > two.md
"$PY" "$ROOT/python/scripts/mapping_sof.py" strengths.h5 strengths.h5 > self.md
"$PY" - <<'PY'
import re
import h5py
import numpy as np
two, self_ = open("two.md").read(), open("self.md").read()
for name in ("strengths.h5", "shared.h5"):
    with h5py.File(name, "r") as f:
        m = f["summary/metrics"]
        coord = f["summary/coordinates/field.sof_m"][:]
        got = dict(zip(coord, zip(m["size_effect.paired_slope"][:], m["size_effect.paired_slope_lower"][:],
                                  m["size_effect.paired_slope_upper"][:])))
    section = two.split(f"### {name}: ", 1)[1].split("###", 1)[0]
    rows = re.findall(r"field\.sof_m = (\S+): paired b \(0\.3 against 0\.4 mm\) = (\S+) ± (\S+) \(95 %, (\d+)", section)
    assert len(rows) == 2, section
    for sof, b, h, n in rows:
        want, lo, hi = got[float(sof)]
        assert int(n) == 8, (name, sof, n)
        assert abs(float(b) - want) <= 5e-4, (name, sof, b, want)
        assert abs(float(h) / (0.5 * (hi - lo)) - 1) <= 0.01, (name, sof, h, lo, hi)
        print(f"{name} SOF {sof}: b {b} ± {h}, runner {want:+.4f} [{lo:+.4f}, {hi:+.4f}]")
# against itself: every ratio exactly 1, every slope difference exactly 0
pairs = self_.split("sigma ratio on the same fields", 1)[1]
ratios = re.findall(r"^\| (\S+) \| (\S+) \| (\d+) \| (.*) \| (.*) \|$", pairs, re.M)
assert len(ratios) == 4, pairs
for sof, d, n, sigma, mr in ratios:
    assert n == "8" and sigma == "1.000 [1.000, 1.000]" and mr == "1.00 [1.00, 1.00]", (sof, d, sigma, mr)
diffs = re.findall(r"b here minus b there = (\S+) ± (\S+)", pairs)
assert len(diffs) == 2 and all(float(x) == 0 and float(h) == 0 for x, h in diffs), diffs
# the shared mapping is paired with the default on the same fields: 8 pairs per cell
shared = two.split("shared.h5 against strengths.h5", 1)[1]
assert len(re.findall(r"^\| \S+ \| \S+ \| 8 \| ", shared, re.M)) == 4, shared
print("self-comparison exact; the shared file pairs 8 realizations per cell")
PY
