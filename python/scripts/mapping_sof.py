#!/usr/bin/python3
"""Field mappings against the SOF (docs/model.md 4), from rftdem results files, as Markdown.

Each file is one field-to-bond mapping run over the same SOFs with paired streams (the same
seed: realization i sees the same standard-normal field in every file, SOF and size). For each
file, SOF and size: N, sigma_c and m (the control variate where the study used it and did not
fall back, else least squares) with their 95 % intervals, and the correlation of a particle's
strength with its mean and with its weakest ball's field coefficient; per SOF the paired slope
b of ln sigma on ln d between the smallest and the largest size the files share (t interval
over the realizations). Then, for each further file against the first, the paired ratio of
strengths on the same fields, per SOF and size.

    /usr/bin/python3 python/scripts/mapping_sof.py results/sof_sweep.h5 results/before_settled/research/size_mechanisms_sof_shared.h5

Works on files still being written (`rftdem report` reads them as a single-writer reader).
"""
import json
import math
import os
import subprocess
import sys

try:
    import h5py
    import numpy as np
except ImportError as e:  # Debian's python3 has them (scripts/setup.sh installs python3-h5py)
    sys.exit(f"{e}: run this with Debian's /usr/bin/python3")

from size_mechanisms import corr  # noqa: E402  (beside this script)
from student_t import t975  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # the repository
# the build beside the sources, unless RFTDEM_BIN names another
BIN = os.environ.get("RFTDEM_BIN") or os.path.join(ROOT, "build", "app", "rftdem")


def mean_ci(x):
    """Mean and 95 % t half-width of a sample (nan half-width below two values)."""
    x = np.asarray(x, dtype=float)
    if len(x) < 2:
        return (float(x.mean()) if len(x) else math.nan), math.nan
    return float(x.mean()), t975(len(x) - 1) * float(x.std(ddof=1)) / math.sqrt(len(x))


def load(path):
    out = subprocess.run([BIN, "report", path, "--format", "json"], capture_output=True,
                         text=True)
    if out.returncode != 0:
        sys.exit(f"{path}: rftdem report failed: {out.stderr.strip()}")
    r = json.loads(out.stdout)
    with h5py.File(path, "r", swmr=True) as f:
        text = f["study_text"].asstr()[()]
    r["mapping"] = next((line.split("=", 1)[1].strip() for line in text.splitlines()
                         if line.startswith("properties")), "?")
    # the swept key (field.sof_m in the SOF sweep; any one key works)
    keys = [k for c in r["cells"] for k in c["coordinates"] if k != "diameter_mm"]
    r["key"] = keys[0] if keys else "-"
    for c in r["cells"]:
        c["x"] = c["coordinates"].get(r["key"], 0.0)
    sof_of_cell = {c["sweep_point"]: c["x"] for c in r["cells"]}
    # failed crushes only: (sof, d_mm, realization) -> record
    r["by"] = {}
    for rec in r["realizations"]:
        if rec["failed_by_drop"]:
            key = (sof_of_cell[rec["sweep_point"]], round(rec["diameter_m"] * 1e3, 6),
                   rec["realization"])
            r["by"][key] = rec
    return r


def num(x):
    """A report value as a float: an interval the report could not give (null) is nan."""
    return math.nan if x is None else float(x)


def estimate(cell):
    """(name, sigma_c, lower, upper, m, lower, upper) of the cell's best estimator."""
    m = cell.get("metrics", {})
    if m.get("cv.used") == 1:
        return ("cv",) + tuple(num(m.get(k)) for k in (
            "cv.characteristic_strength_mpa", "cv.characteristic_strength_mpa_lower",
            "cv.characteristic_strength_mpa_upper", "cv.weibull_modulus",
            "cv.weibull_modulus_lower", "cv.weibull_modulus_upper"))
    lsq = cell.get("lsq", {})
    if lsq.get("sigma_c_mpa") is None or lsq.get("m") is None:
        return None
    return ("lsq",) + tuple(num(lsq.get(k)) for k in (
        "sigma_c_mpa", "sigma_c_lower_mpa", "sigma_c_upper_mpa", "m", "m_lower", "m_upper"))


def table(r, sizes):
    print(f"### {r['file']}: the field drives {r['mapping']}\n")
    print(f"| {r['key']} | d (mm) | N | estimator | sigma_c [95 %] MPa | m [95 %] "
          "| corr(sigma, mean coef.) | corr(sigma, min coef.) |")
    print("|---|---|---|---|---|---|---|---|")
    cells = sorted(r["cells"], key=lambda c: (c["x"], c["diameter_m"]))
    for c in cells:
        sof, d = c["x"], round(c["diameter_m"] * 1e3, 6)
        if d not in sizes:
            continue
        recs = [v for (s, dd, _), v in r["by"].items() if s == sof and dd == d]
        sig = [v["crushing_strength_mpa"] for v in recs]
        e = estimate(c)
        est = "-" if e is None else (f"{e[0]} | {e[1]:.2f} [{e[2]:.2f}, {e[3]:.2f}] | "
                                      f"{e[4]:.2f} [{e[5]:.2f}, {e[6]:.2f}]")
        if e is None:
            est = "- | - | -"
        print(f"| {sof:g} | {d:g} | {len(recs)} | {est} | "
              f"{corr(sig, [v['field_mean'] for v in recs]):.2f} | "
              f"{corr(sig, [v['field_min'] for v in recs]):.2f} |")
    print()
    small, large = min(sizes), max(sizes)
    for sof in sorted({k[0] for k in r["by"]}):
        bs = slopes(r, sof, small, large)
        b, h = mean_ci(list(bs.values())) if bs else (math.nan, math.nan)
        print(f"- {r['key']} = {sof:g}: paired b ({small:g} against {large:g} mm) = {b:+.3f} ± {h:.3f} "
              f"(95 %, {len(bs)} realizations)")
    print()


def slopes(r, sof, small, large):
    """realization -> its own size-effect slope ln(sigma_large / sigma_small) / ln(large / small)."""
    by = r["by"]
    return {i: math.log(by[(sof, large, i)]["crushing_strength_mpa"] /
                        by[(sof, small, i)]["crushing_strength_mpa"]) / math.log(large / small)
            for (s, d, i) in by if s == sof and d == small and (sof, large, i) in by}


def m_ratio(la, lb, rng, reps=4000):
    """m here over m there as sd(ln sigma there) / sd(ln sigma here) (a Weibull sample's sd of
    ln sigma is pi / (m sqrt 6)), with a percentile interval from resampling the realizations
    in pairs: both files' crushes of realization i share its field, so resampling them together
    keeps what the pairing cancels."""
    if len(la) < 4:
        return "-"
    ratio = lambda x, y: np.std(x, ddof=1) / np.std(y, ddof=1)
    idx = rng.integers(0, len(la), size=(reps, len(la)))
    boot = np.array([ratio(la[i], lb[i]) for i in idx if np.std(lb[i]) > 0])
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return f"{ratio(la, lb):.2f} [{lo:.2f}, {hi:.2f}]"


def paired(a, b, sizes):
    print(f"### {b['file']} against {a['file']}: sigma ratio on the same fields\n")
    print(f"| {a['key']} | d (mm) | pairs | geometric-mean ratio [95 %] "
          "| m ratio, here / there [95 %] |")
    print("|---|---|---|---|---|")
    rng = np.random.default_rng(1)
    for sof in sorted({k[0] for k in a["by"]} & {k[0] for k in b["by"]}):
        for d in sorted(sizes):
            keys = [k for k in a["by"] if k[0] == sof and k[1] == d and k in b["by"]]
            if not keys:
                continue
            la = np.log([a["by"][k]["crushing_strength_mpa"] for k in keys])
            lb = np.log([b["by"][k]["crushing_strength_mpa"] for k in keys])
            mu, h = mean_ci(lb - la)
            print(f"| {sof:g} | {d:g} | {len(keys)} | {math.exp(mu):.3f} "
                  f"[{math.exp(mu - h):.3f}, {math.exp(mu + h):.3f}] | {m_ratio(la, lb, rng)} |")
    print()
    # The slopes' difference realization by realization: on a shared stream (the same field in
    # both files) the pairing cancels the field's own luck; where the streams differ the
    # differences are still independent across realizations, so the t interval stays valid.
    small, large = min(sizes), max(sizes)
    for sof in sorted({k[0] for k in a["by"]} & {k[0] for k in b["by"]}):
        sa, sb = slopes(a, sof, small, large), slopes(b, sof, small, large)
        diff = [sb[i] - sa[i] for i in sa if i in sb]
        if not diff:
            continue
        mu, h = mean_ci(diff)
        print(f"- {a['key']} = {sof:g}: b here minus b there = {mu:+.3f} ± {h:.3f} "
              f"(95 %, {len(diff)} realizations)")
    print()


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    runs = [load(p) for p in sys.argv[1:]]
    sizes = set.intersection(*({k[1] for k in r["by"]} for r in runs))
    if len(sizes) < 1:
        sys.exit("the files share no particle size with failed crushes")
    for r in runs:
        table(r, sizes)
    for r in runs[1:]:
        paired(runs[0], r, sizes)


if __name__ == "__main__":
    main()
