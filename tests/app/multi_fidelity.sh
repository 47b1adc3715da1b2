#!/usr/bin/env bash
# Multi-fidelity Monte Carlo end to end (docs/model.md 5): `rftdem run` crushes the study, then
# its low fidelity (a 4 times faster plate) on the same fields into <stem>.low.h5, and prints
# the multi-fidelity table; the low fidelity's realization i is the study's field i, to the
# last bit; a second run resumes both; `rftdem report` finds the low fidelity by itself; and a
# low fidelity that would change the fields is refused before any crush, naming the key.
set -euo pipefail
BIN="$1"; SRC="$2"; WORK="$3"
PY=/usr/bin/python3; [ -x "$PY" ] || PY=python3
rm -rf "$WORK"; mkdir -p "$WORK"; cp "$SRC/studies/tiny.toml" "$WORK/"
cd "$WORK"
SET=(--set monte_carlo.realizations=8 --set monte_carlo.low_fidelity_ratio=4
     --set 'monte_carlo.low_fidelity=["loading.plate_velocity_m_per_s=0.8"]')
"$BIN" run tiny.toml -j 2 "${SET[@]}" -o mf.h5 > run.txt
grep -q "^multi-fidelity" run.txt || { echo "no multi-fidelity table"; cat run.txt; exit 1; }
grep -q "low fidelity: 32 realization(s) run" run.txt || { echo "not 4 x 8 low-fidelity crushes"; cat run.txt; exit 1; }
"$PY" - <<'PY'
import h5py
with h5py.File("mf.h5", "r") as f, h5py.File("mf.low.h5", "r") as g:
    hi, lo = f["realizations"], g["realizations"]
    assert lo.attrs["count"] == 32, lo.attrs["count"]
    low = {int(i): k for k, i in enumerate(lo["realization"][:])}
    for k in range(hi.attrs["count"]):
        j = low[int(hi["realization"][k])]
        # the same stream on the same packing: the same field, equal to the last bit
        for col in ("seed", "field_mean", "field_min", "field_max", "bonds_total"):
            assert hi[col][k] == lo[col][j], (col, k)
        # the plate 4 times faster: fewer steps for the same crush
        assert lo["steps"][j] < hi["steps"][k], k
    assert "plate_velocity_m_per_s = 0.8" in g["study_text"][()].decode()
PY
"$BIN" run tiny.toml -j 2 "${SET[@]}" -o mf.h5 > again.txt
grep -q "0 realization(s) run, 8 resumed" again.txt || { echo "the study did not resume"; cat again.txt; exit 1; }
grep -q "low fidelity: 0 realization(s) run, 32 resumed" again.txt || { echo "the low fidelity did not resume"; cat again.txt; exit 1; }
"$BIN" report mf.h5 > report.txt
grep -q "^multi-fidelity" report.txt || { echo "report found no low fidelity"; cat report.txt; exit 1; }
# Refused before any crush, naming the key (exit 2, no results file made).
refuse() {  # refuse <expected text> <low_fidelity list>
  if "$BIN" run tiny.toml -j 1 --set monte_carlo.realizations=8 --set "monte_carlo.low_fidelity=$2" -o bad.h5 > /dev/null 2> err.txt; then
    echo "accepted low_fidelity = $2"; exit 1; fi
  grep -q "$1" err.txt || { echo "low_fidelity = $2: no '$1' in:"; cat err.txt; exit 1; }
  [ ! -e bad.h5 ] || { echo "low_fidelity = $2 left a results file"; exit 1; }
}
refuse "would change the fields" '["field.cov=0.9"]'
refuse "would change the fields" '["specimen.diameters_mm=[0.3]"]'
refuse 'not "key=value"' '["loading.plate_velocity_m_per_s"]'
refuse "is no study key" '["loading.plate_speed=1"]'
refuse "loading.plate_velocity_m_per_s" '["loading.plate_velocity_m_per_s=-1"]'
# A low-fidelity file of another seed cannot hold the same fields.
"$BIN" -q run tiny.toml -j 2 --set monte_carlo.realizations=4 --set study.seed=99 -o other.h5 > /dev/null
if "$BIN" report mf.h5 --low-fidelity other.h5 > /dev/null 2> err.txt; then echo "paired another seed"; exit 1; fi
grep -q "study.seed differs" err.txt || { echo "no reason given:"; cat err.txt; exit 1; }
echo "multi-fidelity: ok"
