#!/usr/bin/python3
"""The evidence table of the readings (docs/readings.md) from the files scripts/readings.sh wrote.

Per variant: the crushes that failed, sigma_c and m of the least-squares Weibull fit with their
bootstrap intervals (as `rftdem report` computes them), the share of bond breaks in shear, the
mean steps and bonds per crush; and, against its reference variant on the same fields, the
geometric mean of sigma(variant) / sigma(reference) over the paired realizations with its 95 %
t interval (over the pairs' ln ratios).

    /usr/bin/python3 scripts/readings_table.py results/readings > results/readings/table.md
"""
import json
import math
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(HERE, "python", "scripts"))
from student_t import t975  # noqa: E402

# variant -> the variant it is paired against (the rest: against "average", the settled reading)
REFERENCE = {
    "average": "peak",
    "balls_fine": "average",
    "balls_coarse": "average",
    "homogeneous_peak": "homogeneous_average",
    "cov1_half_speed": "cov1",
    "d18_half_speed": "d18",
}
ORDER = ["peak", "average", "strengths_only", "gap_0", "gap_0.02", "gap_0.1", "random_direction",
         "source_level", "stiffness_distance", "moment_half", "radius_half",
         "balls_fine", "balls_coarse", "homogeneous_average", "homogeneous_peak", "cov1",
         "cov1_half_speed", "d18", "d18_half_speed"]
NO_REFERENCE = {"peak", "homogeneous_average", "cov1", "d18"}


def report(path):
    rftdem = os.path.join(HERE, "build", "app", "rftdem")
    out = subprocess.run([rftdem, "report", path, "--format", "json"], check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out)


def paired(a_rows, b_rows):
    """Geometric mean of sigma_b / sigma_a over realizations both crushed to failure."""
    a = {r["realization"]: r for r in a_rows if r["failed_by_drop"]}
    logs = [math.log(r["crushing_strength_mpa"] / a[r["realization"]]["crushing_strength_mpa"])
            for r in b_rows if r["failed_by_drop"] and r["realization"] in a]
    n = len(logs)
    if n == 0:
        return None
    if n == 1:  # one homogeneous crush each: the ratio, no interval
        return 1, math.exp(logs[0]), None, None
    mean = sum(logs) / n
    sd = math.sqrt(sum((x - mean) ** 2 for x in logs) / (n - 1))
    half = t975(n - 1) * sd / math.sqrt(n)
    return n, math.exp(mean), math.exp(mean - half), math.exp(mean + half)


def fmt(v, digits=2):
    return "-" if v is None else f"{v:.{digits}f}"


def main(folder):
    names = [n for n in ORDER if os.path.exists(os.path.join(folder, n + ".h5"))]
    data = {n: report(os.path.join(folder, n + ".h5")) for n in names}
    print("| variant | N | sigma_c LSQ [95 %] MPa | m LSQ [95 %] | shear share | steps | bonds "
          "| against | sigma ratio [95 %] (pairs) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for n in names:
        d = data[n]
        cell = d["cells"][0]
        rows = d["realizations"]
        if not rows:  # a variant that has not stored a crush yet
            continue
        lsq = cell["lsq"]
        tension = sum(r["bonds_broken_tension"] for r in rows)
        shear = sum(r["bonds_broken_shear"] for r in rows)
        share = shear / (tension + shear) if tension + shear else None
        steps = sum(r["steps"] for r in rows) / len(rows)
        bonds = sum(r["bonds_total"] for r in rows) / len(rows)
        ref = REFERENCE.get(n, None if n in NO_REFERENCE else "average")
        ratio = paired(data[ref]["realizations"], rows) if ref in data else None
        if len(rows) >= 3 and lsq.get("sigma_c_mpa") is not None:
            sig = (f"{fmt(lsq['sigma_c_mpa'])} [{fmt(lsq['sigma_c_lower_mpa'])}, "
                   f"{fmt(lsq['sigma_c_upper_mpa'])}]")
            m = f"{fmt(lsq['m'])} [{fmt(lsq['m_lower'])}, {fmt(lsq['m_upper'])}]"
        else:  # one crush (a homogeneous particle): its strength, no fit
            sig = f"{fmt(rows[0]['crushing_strength_mpa'])} (one crush)"
            m = "-"
        if ratio is None:
            rat = "-"
        elif ratio[2] is None:
            rat = f"{ratio[1]:.3f} (1)"
        else:
            rat = f"{ratio[1]:.3f} [{ratio[2]:.3f}, {ratio[3]:.3f}] ({ratio[0]})"
        print(f"| {n} | {cell['failures']} | {sig} | {m} | {fmt(share)} | {steps:,.0f} | "
              f"{bonds:,.0f} | {ref or '-'} | {rat} |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "results", "readings"))
