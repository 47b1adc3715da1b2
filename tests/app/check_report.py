"""Checks rftdem's JSON and CSV reports against the realizations they list.

The mean and standard deviation of the strengths and the least-squares Weibull fit
(docs/model.md 5: P_s = 1 - i/(N+1), y = ln ln(1/P_s) on x = ln sigma) are recomputed here from
the per-realization strengths, independently of rftdem's code; they must agree to round-off
(1e-9 relative: both are a few dozen floating-point operations on the same doubles)."""
import csv
import json
import math
import sys

report = json.load(open(sys.argv[1]))
cells_csv = list(csv.DictReader(open(sys.argv[2])))
real_csv = list(csv.DictReader(open(sys.argv[3])))
breaks_csv = list(csv.DictReader(open(sys.argv[4])))


def close(a, b, what, rel=1e-9):
    assert a is not None and b is not None, f"{what}: missing ({a}, {b})"
    assert abs(a - b) <= rel * max(abs(a), abs(b), 1e-300), f"{what}: {a} != {b}"


reals = report["realizations"]
assert len(reals) == 6, f"expected 6 realizations (--set monte_carlo.realizations=6), got {len(reals)}"
assert len(real_csv) == len(reals)
assert report["study"] == "tiny"
for r, row in zip(reals, real_csv):
    close(float(row["crushing_strength_mpa"]), r["crushing_strength_mpa"], "csv strength")
    assert row["seed"] == r["seed"], "seeds are exact text"
    # each crush carries its cell's coordinates: the diameter it was crushed at, in mm
    close(float(row["coordinates_diameter_mm"]), r["diameter_m"] * 1e3, "csv diameter coordinate")
    # sigma = F_p / d^2 with F in N and d in mm gives MPa
    close(r["crushing_strength_mpa"], r["crushing_force_n"] / (r["diameter_m"] * 1e3) ** 2, "sigma = F/d^2")
    assert r["field_cov"] > 0.2, f"--set field.cov=0.6 reached the field: cov {r['field_cov']}"

for cell in report["cells"]:
    s = sorted(r["crushing_strength_mpa"] for r in reals if r["sweep_point"] == cell["sweep_point"] and r["failed_by_drop"])
    n = len(s)
    assert cell["failures"] == n and cell["records"] == 6
    mean = sum(s) / n
    sd = math.sqrt(sum((v - mean) ** 2 for v in s) / (n - 1))
    close(cell["mean_strength_mpa"], mean, "mean strength")
    close(cell["sd_strength_mpa"], sd, "sd of strength")
    x = [math.log(v) for v in s]
    y = [math.log(math.log(1 / (1 - (i + 1) / (n + 1)))) for i in range(n)]
    mx, my = sum(x) / n, sum(y) / n
    m = sum((a - mx) * (b - my) for a, b in zip(x, y)) / sum((a - mx) ** 2 for a in x)
    sigma_c = math.exp(mx - my / m)
    close(cell["lsq"]["m"], m, "least-squares m")
    close(cell["lsq"]["sigma_c_mpa"], sigma_c, "least-squares sigma_c")
    lo, hi = cell["lsq"]["m_lower"], cell["lsq"]["m_upper"]
    if n >= 5:
        assert lo is not None and lo <= hi, f"interval [{lo}, {hi}]"
    else:
        assert lo is None and hi is None, "too few failures for an interval: null, not a number"
    assert cell["size_effect"]["slope"] is None, "one size: no size effect, null"
    row = next(c for c in cells_csv if int(c["sweep_point"]) == cell["sweep_point"])
    close(float(row["lsq_m"]), m, "csv m")
    assert row["size_effect_slope"] == "", "missing values are empty in CSV"
# The crack record: one row per broken bond, as many as the counts say, in the order they
# broke, inside the particle: a contact point lies within d/2 plus a ball radius (0.04 mm) of
# the centre before loading, and the compressed particle bulges sideways by less than the
# plate's travel, at most 30 % of d (loading.max_displacement_ratio): so within 0.65 d + 0.04 mm.
total = 0
for r in reals:
    rows = [b for b in breaks_csv if int(b["sweep_point"]) == r["sweep_point"] and int(b["realization"]) == r["realization"]]
    assert len(rows) == r["bonds_broken_tension"] + r["bonds_broken_shear"], "one break row per broken bond"
    assert sum(int(b["break_tension"]) for b in rows) == r["bonds_broken_tension"], "tension count"
    assert r["breaks"] == len(rows), "the realization row counts its breaks"
    steps = [int(b["break_step"]) for b in rows]
    assert steps == sorted(steps), "breaks in the order they happened"
    for b in rows:
        # tiny.toml's plate moves at 0.2 m/s from t = 0
        close(float(b["break_plate_displacement_m"]), 0.2 * float(b["break_time_s"]), "plate travel = v t", 1e-12)
        radius = math.sqrt(sum(float(b[k]) ** 2 for k in ("break_x_m", "break_y_m", "break_z_m")))
        assert radius <= r["diameter_m"] * 0.65 + 0.04e-3, f"break at {radius} m from the centre"
        c = float(b["break_coefficient"])
        assert 0 < c < 50, f"coefficient {c}"
    total += len(rows)
assert total > 0, "the crushes broke bonds"
print(f"report: {len(reals)} realizations, {len(report['cells'])} cell(s); mean, sd and the "
      f"least-squares fit agree with an independent computation")
