#!/usr/bin/env bash
# Sequential Monte Carlo: cells grow through fixed checkpoints until their interval targets
# are met. The decisions depend only on the first N_k realizations of a cell, so 1 and 2
# threads give the same file, and a run killed mid-way resumes to the same answer.
set -euo pipefail
BIN="$1"; SRC="$2"; WORK="$3"
PY=/usr/bin/python3; [ -x "$PY" ] || PY=python3
rm -rf "$WORK"; mkdir -p "$WORK"; cp "$SRC/studies/tiny.toml" "$WORK/"
cd "$WORK"
# Checkpoints 6, 9, 14, 21, 32, 40. A 15 % half-width on sigma_c needs about
# (1.96 * 0.3 / 0.15)^2 = 15 realizations at a strength COV of 0.3: at least one move.
SET=(--set monte_carlo.realizations=6 --set monte_carlo.max_realizations=40
     --set monte_carlo.target_strength_half_width=0.15)
"$BIN" run tiny.toml -j 1 "${SET[@]}" -o one.h5 > one.txt
grep -q "checkpoint" one.txt || { echo "no checkpoint was passed"; cat one.txt; exit 1; }
"$BIN" -q run tiny.toml -j 2 "${SET[@]}" -o two.h5 > /dev/null
"$PY" "$SRC/compare_results.py" one.h5 two.h5
# Kill a run after its first stored realization beyond the first checkpoint, resume it.
"$BIN" run tiny.toml -j 1 "${SET[@]}" -o killed.h5 > kill.txt 2>&1 &
pid=$!
for _ in $(seq 1 1200); do
  if grep -q "checkpoint" kill.txt 2>/dev/null; then break; fi
  sleep 0.1
done
sleep 1
kill -9 $pid || true
wait $pid 2>/dev/null || true
"$BIN" -q run tiny.toml -j 2 "${SET[@]}" -o killed.h5 > /dev/null
"$PY" "$SRC/compare_results.py" one.h5 killed.h5
"$BIN" report one.h5 --format json > one.json
"$PY" - <<'PY'
import json
r = json.load(open("one.json"))
for c in r["cells"]:
    rule, n = c["metrics"]["mc.stop_rule"], c["metrics"]["mc.checkpoint_realizations"]
    assert n in (6, 9, 14, 21, 32, 40), f"N = {n} is not a checkpoint"
    assert c["records"] == n, f"{c['records']} records for checkpoint {n}"
    width = 0.5 * (c["lsq"]["sigma_c_upper_mpa"] - c["lsq"]["sigma_c_lower_mpa"]) / c["lsq"]["sigma_c_mpa"]
    if rule == 1:
        assert width <= 0.15, f"stopped as met with half-width {width:.3f}"
    else:
        assert rule == 2 and n == 40, f"stop rule {rule} at N = {n}"
    print(f"cell {c['label']}: N = {n}, sigma_c half-width {100 * width:.1f} %, stop rule {rule}")
PY
echo "sequential Monte Carlo: identical for 1 and 2 threads and after a kill"
