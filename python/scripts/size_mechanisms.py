#!/usr/bin/python3
"""The size-effect evidence of docs/model.md 4 from rftdem results files, as Markdown tables.

For each results file (one field mapping each, paired streams): per size the number of
failures, sigma_c and m (least squares) with their bootstrap intervals, the slope b of
ln sigma_c on ln d with its t interval; the paired ratio of each realization's strength at
the largest and the smallest size (mean and 95 % t interval); and the correlation of a
particle's strength with its mean coefficient and with its weakest ball's coefficient.

    /usr/bin/python3 python/scripts/size_mechanisms.py studies/size_mechanisms.h5 studies/size_mechanisms_shared.h5
"""
import math
import sys

try:
    import h5py
    import numpy as np
except ImportError as e:  # Debian's python3 has them (scripts/setup.sh installs python3-h5py)
    sys.exit(f"{e}: run this with Debian's /usr/bin/python3")

from student_t import t975  # noqa: E402  (beside this script)


def mapping_of(study_text):
    for line in study_text.splitlines():
        if line.startswith("properties"):
            return line.split("=", 1)[1].strip()
    return "?"


def corr(x, y):
    """Pearson correlation; nan for fewer than 3 values or a constant column (no field: COV 0)."""
    if len(x) < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return math.nan
    return float(np.corrcoef(x, y)[0, 1])


def report(path):
    with h5py.File(path, "r") as f:
        text = f["study_text"].asstr()[()]
        r = f["realizations"]
        sp = r["sweep_point"][:]
        real = r["realization"][:]
        d = r["diameter_m"][:] * 1e3
        sigma = r["crushing_strength_mpa"][:]
        failed = r["failed_by_drop"][:].astype(bool)
        fmean = r["field_mean"][:]
        fmin = r["field_min"][:]
        s = f["summary"]
        rows = []
        for k in range(s["sweep_point"].shape[0]):
            rows.append({name: s[name][k] for name in (
                "diameter_m", "realizations", "lsq_characteristic_strength_mpa",
                "lsq_characteristic_strength_mpa_lower", "lsq_characteristic_strength_mpa_upper",
                "lsq_weibull_modulus", "lsq_weibull_modulus_lower", "lsq_weibull_modulus_upper",
                "mle_weibull_modulus", "size_effect_slope", "size_effect_slope_lower",
                "size_effect_slope_upper")})
    print(f"### {path}: field drives {mapping_of(text)}\n")
    print("| d (mm) | N | sigma_c LSQ [95 %] MPa | m LSQ [95 %] | m ML | corr(sigma, mean coef.) | corr(sigma, min coef.) |")
    print("|---|---|---|---|---|---|---|")
    for row in rows:
        dm = row["diameter_m"] * 1e3
        sel = failed & np.isclose(d, dm)
        c_mean, c_min = corr(sigma[sel], fmean[sel]), corr(sigma[sel], fmin[sel])
        print(f"| {dm:.2f} | {row['realizations']} | {row['lsq_characteristic_strength_mpa']:.2f} "
              f"[{row['lsq_characteristic_strength_mpa_lower']:.2f}, {row['lsq_characteristic_strength_mpa_upper']:.2f}] "
              f"| {row['lsq_weibull_modulus']:.2f} [{row['lsq_weibull_modulus_lower']:.2f}, "
              f"{row['lsq_weibull_modulus_upper']:.2f}] | {row['mle_weibull_modulus']:.2f} | {c_mean:.2f} | {c_min:.2f} |")
    b = rows[0]
    print(f"\nsize-effect slope b = {b['size_effect_slope']:.3f} [{b['size_effect_slope_lower']:.3f}, "
          f"{b['size_effect_slope_upper']:.3f}] (t interval over the sizes' sigma_c)")
    sizes = sorted(set(np.round(d, 6)))
    small, large = sizes[0], sizes[-1]
    by = {}
    for i in range(len(sigma)):
        if failed[i]:
            by.setdefault(real[i], {})[round(d[i], 6)] = sigma[i]
    ratios = np.array([v[large] / v[small] for v in by.values() if small in v and large in v])
    if len(ratios) > 1:
        m, sd = ratios.mean(), ratios.std(ddof=1)
        h = t975(len(ratios) - 1) * sd / math.sqrt(len(ratios))
        # the paired ratio's slope: ln(ratio) / ln(d_large / d_small)
        lr = np.log(ratios)
        bm = lr.mean() / math.log(large / small)
        bh = t975(len(lr) - 1) * lr.std(ddof=1) / math.sqrt(len(lr)) / math.log(large / small)
        print(f"paired ratio sigma({large:g} mm) / sigma({small:g} mm) over {len(ratios)} realizations: "
              f"{m:.3f} +- {h:.3f} (95 %); paired slope {bm:.3f} +- {bh:.3f}")
    print()


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    for p in sys.argv[1:]:
        report(p)
