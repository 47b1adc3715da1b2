#!/usr/bin/env bash
# The control-variate estimator end to end (docs/model.md 5.3): field draws are stored beside
# the crushes, bit-identical for 1 and 2 threads; a crushed realization's draw is its own
# field (the same statistics as its record); an existing plain file gains the estimator
# without a crush; and with a field too weak to matter (COV 1e-5, where round-off sets the
# scatter: m is about 500) the estimator falls back to plain by itself and says so. (At COV
# 0.001 the field still explains about half of a 1 % scatter here: it does not fall back.)
set -euo pipefail
BIN="$1"; SRC="$2"; WORK="$3"
PY=/usr/bin/python3; [ -x "$PY" ] || PY=python3
rm -rf "$WORK"; mkdir -p "$WORK"; cp "$SRC/studies/tiny.toml" "$WORK/"
cd "$WORK"
SET=(--set monte_carlo.realizations=12 --set monte_carlo.estimator=control_variate
     --set monte_carlo.field_draws=400)
"$BIN" run tiny.toml -j 1 "${SET[@]}" -o one.h5 > one.txt
grep -q "^control variate" one.txt || { echo "no control-variate table"; cat one.txt; exit 1; }
"$BIN" -q run tiny.toml -j 2 "${SET[@]}" -o two.h5 > /dev/null
"$PY" "$SRC/compare_results.py" one.h5 two.h5
# A plain file of the same crushes: switching the estimator on adds draws, not crushes.
"$BIN" -q run tiny.toml -j 2 --set monte_carlo.realizations=12 -o later.h5 > /dev/null
"$BIN" run tiny.toml -j 2 "${SET[@]}" -o later.h5 > later.txt
grep -q "0 realization(s) run, 12 resumed" later.txt || { echo "the estimator switch re-ran crushes"; cat later.txt; exit 1; }
"$PY" "$SRC/compare_results.py" one.h5 later.h5
# The threshold is raised as well: at COV 1e-5 what little correlation round-off leaves
# depends on the build (a Debug build without -march=native found an adjusted R^2 of 0.39).
"$BIN" -q run tiny.toml -j 2 "${SET[@]}" --set field.cov=1e-5 --set monte_carlo.control_min_r2=0.95 -o weak.h5 > /dev/null
"$BIN" report weak.h5 > weak.txt
grep -q "plain (weak correlation)" weak.txt || { echo "no fallback reported"; cat weak.txt; exit 1; }
"$PY" - <<'PY'
import h5py, numpy as np
for name in ("one.h5", "weak.h5"):
    with h5py.File(name, "r") as f:
        r, d = f["realizations"], f["field_draws"]
        assert d.attrs["count"] == 400, d.attrs["count"]
        draws = {(int(s), int(i)): k for k, (s, i) in enumerate(zip(d["sweep_point"][:], d["realization"][:]))}
        for k in range(r.attrs["count"]):
            j = draws[(int(r["sweep_point"][k]), int(r["realization"][k]))]
            # the same stream, the same field, the same arithmetic: equal to the last bit
            assert d["mean"][j] == r["field_mean"][k] and d["min"][j] == r["field_min"][k], (name, k)
        for col in ("mean", "min", "low_mean", "cap_mean"):
            v = d[col][:]
            assert d[col].attrs["unit"] == "1" and d[col].attrs["description"], col
            assert np.all(v > 0), col
        # smoothed minimum between the minimum and the mean, draw by draw
        assert np.all(d["min"][:] <= d["low_mean"][:]) and np.all(d["low_mean"][:] <= d["mean"][:])
        m = f["summary/metrics"]
        for col in ("cv.used", "cv.adjusted_r_squared", "cv.characteristic_strength_mpa", "moments.weibull_modulus"):
            assert col in m and m[col].attrs["description"], (name, col)
        used, why = m["cv.used"][0], m["cv.fallback"][0]
        if name == "weak.h5":
            assert used == 0 and why == 1, (used, why)
        print(f"{name}: used {used:.0f}, adjusted R^2 {m['cv.adjusted_r_squared'][0]:.2f}, "
              f"sigma_c cv {m['cv.characteristic_strength_mpa'][0]:.2f} MPa, "
              f"moments {m['moments.characteristic_strength_mpa'][0]:.2f} MPa")
PY
# The paired cost table: two plate velocities over the same 6 fields. Against itself the
# reference's ratio is exactly 1 (the same crushes); the other point's interval is finite and
# its crushes at twice the speed take fewer steps.
cat > pair.toml <<'TOML'
[study]
base = "tiny.toml"
[monte_carlo]
realizations = 6
[[sweep]]
key = "loading.plate_velocity_m_per_s"
values = [0.2, 0.4]
TOML
"$BIN" -q run pair.toml -j 2 > /dev/null
"$BIN" report pair.h5 --cost > cost.txt
"$PY" - <<'PY'
lines = open("cost.txt").read().split("paired against", 1)[1].splitlines()
rows = [l.split("d=0.4mm", 1)[1].split() for l in lines if l.startswith("loading.plate_velocity")]
assert len(rows) == 2, rows
ref, fast = rows
assert ref[0] == "6" and ref[1:4] == ["1.000", "[1.000,", "1.000]"], ref
lo, hi = float(fast[2].strip("[,")), float(fast[3].strip("]"))
assert lo <= float(fast[1]) <= hi and hi - lo < 1, fast
assert float(fast[-1]) < float(ref[-1]), (fast, ref)  # fewer steps at twice the speed
print("cost table:", " ".join(fast))
# Every realization row carries its sweep coordinates: point 0 ran at 0.2 m/s, point 1 at 0.4.
import h5py, numpy as np
with h5py.File("pair.h5", "r") as f:
    r = f["realizations"]
    v = r["coordinates/loading.plate_velocity_m_per_s"][:]
    assert r["coordinates/loading.plate_velocity_m_per_s"].attrs["unit"] == "m/s"
    assert np.array_equal(v, np.where(r["sweep_point"][:] == 0, 0.2, 0.4)), v
    assert np.allclose(r["coordinates/diameter_mm"][:], 1e3 * r["diameter_m"][:])
PY
set +e
"$BIN" report pair.h5 --cost --reference 2 > bad.txt 2>&1; code=$?
set -e
[ "$code" = 2 ] && grep -q "sweep points 0 to 1" bad.txt || { echo "a bad --reference was not refused ($code)"; cat bad.txt; exit 1; }
# Two sizes: the paired slope with the control variate. Recomputed here from the file alone
# (each realization's slope of ln sigma on ln d, regressed on the slopes of the logarithms of
# its field statistics, the draws' slopes giving their mean): the adjusted R^2, the estimate
# and its t interval agree with the stored ones to round-off (1e-9), whether the estimate is
# used or falls back.
"$BIN" -q run tiny.toml -j 2 "${SET[@]}" --set 'specimen.diameters_mm=[0.3, 0.4]' -o sizes.h5 > /dev/null
"$BIN" report sizes.h5 > sizes.txt
grep -q "paired .*, cv" sizes.txt || { echo "no paired control variate in the summary"; cat sizes.txt; exit 1; }
"$PY" - <<'PY'
import h5py, numpy as np
# Student's t 0.975 quantiles (n - p - 1 = 9 with two controls, n - 1 = 11, for n = 12)
T975 = {9: 2.2621571627409915, 11: 2.200985160082949}
with h5py.File("sizes.h5", "r") as f:
    r, d, m = f["realizations"], f["field_draws"], f["summary/metrics"]
    diam = f["summary/diameter_m"][:] * 1e3
    sizes = {int(p): diam[int(p)] for p in set(r["sweep_point"][:])}
    lnd = np.log([sizes[p] for p in sorted(sizes)])
    def slopes(rows):  # rows: sweep point -> value per realization
        return {i: np.polyfit(lnd, np.log([rows[p][i] for p in sorted(sizes)]), 1)[0]
                for i in set.intersection(*(set(rows[p]) for p in sizes))}
    y = slopes({p: {int(i): s for i, s, q in zip(r["realization"][:], r["crushing_strength_mpa"][:],
                                                 r["sweep_point"][:]) if q == p} for p in sizes})
    ctl = {}
    for col in ("mean", "low_mean"):  # the default controls
        ctl[col] = slopes({p: {int(i): v for i, v, q in zip(d["realization"][:], d[col][:], d["sweep_point"][:])
                               if q == p} for p in sizes})
    keys = sorted(y)
    Y = np.array([y[i] for i in keys])
    X = np.array([[ctl[c][i] for c in ctl] for i in keys])
    XM = np.array([[ctl[c][i] for c in ctl] for i in sorted(ctl["mean"])])
    n, p = X.shape
    Xc = X - X.mean(0)
    beta = np.linalg.lstsq(Xc, Y - Y.mean(), rcond=None)[0]
    rss = np.sum((Y - Y.mean() - Xc @ beta) ** 2)
    tss = np.sum((Y - Y.mean()) ** 2)
    adj = 1 - (rss / (n - p - 1)) / (tss / (n - 1))
    dlt = XM.mean(0) - X.mean(0)
    se = np.sqrt(rss / (n - p - 1) * (1 / n + dlt @ np.linalg.solve(Xc.T @ Xc, dlt))
                 + beta @ np.cov(XM.T) @ beta / len(XM))
    used = adj >= 0.3
    est = Y.mean() + beta @ dlt if used else Y.mean()
    assert n == 12 and p == 2, (n, p)
    half = T975[n - p - 1] * se if used else T975[n - 1] * Y.std(ddof=1) / np.sqrt(n)
    got = {k: m["size_effect.paired_slope_cv" + k][0] for k in ("", "_lower", "_upper", "_adjusted_r_squared", "_used")}
    for k in ("", "_lower", "_upper", "_adjusted_r_squared", "_used"):
        assert m["size_effect.paired_slope_cv" + k].attrs["description"], k
    want = {"": est, "_lower": est - half, "_upper": est + half, "_adjusted_r_squared": adj, "_used": float(used)}
    for k in want:
        assert abs(got[k] - want[k]) < 1e-9, (k, got[k], want[k])
    print(f"sizes.h5: paired b {Y.mean():.3f}, cv {est:.3f} +- {half:.3f}, adjusted R^2 {adj:.2f}, used {used}")
PY
echo "control variate: draws stored and reproducible, consistent with the crushes, falls back by itself; the paired slope's control variate recomputed"
