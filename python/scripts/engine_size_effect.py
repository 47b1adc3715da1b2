#!/usr/bin/python3
"""The engine's own size effect (docs/model.md 4-5), from homogeneous runs (COV 0: one
deterministic crush per size and loading), as a Markdown table.

For each results file and each sweep point (a plate speed, say): sigma per size, the slope b
of ln sigma on ln d with its 95 % t interval, the plate travel at the peak over d (the strain
at the peak), and where the first bonds broke: the mean |z| / (d/2) of the first 5 % of the
breaks (1: at the plates, 0: on the equator plane; a uniform spread over the sphere's volume
gives 0.5) and the share of those first breaks in tension. Needs the crack record
(output.breaks, on by default).

    /usr/bin/python3 python/scripts/engine_size_effect.py studies/size_homogeneous.h5 studies/size_strain_rate.h5 ...
"""
import math
import sys

try:
    import h5py
    import numpy as np
except ImportError as e:  # Debian's python3 has them (scripts/setup.sh installs python3-h5py)
    sys.exit(f"{e}: run this with Debian's /usr/bin/python3")

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from student_t import t975  # noqa: E402


def slope(d, s):
    x, y = np.log(d), np.log(s)
    n = len(x)
    if n < 2:
        return math.nan, math.nan
    b, a = np.polyfit(x, y, 1)
    if n < 3:
        return b, math.nan
    resid = y - (a + b * x)
    se = math.sqrt(resid @ resid / (n - 2) / ((x - x.mean()) @ (x - x.mean())))
    return b, t975(n - 2) * se


def label_of(f, sweep_point):
    if "summary" in f:
        s = f["summary"]
        for k, sp in enumerate(s["sweep_point"][()]):
            if sp == sweep_point:
                return s["label"].asstr()[k]
    return f"sweep point {sweep_point}"


def main(paths):
    print("| file | point | d (mm) | sigma (MPa) | peak travel / d | first breaks: mean abs(z)/(d/2) | in tension | b [95 %] |")
    print("|---|---|---|---|---|---|---|---|")
    for path in paths:
        with h5py.File(path, "r") as f:
            r = f["realizations"]
            sp = r["sweep_point"][()]
            d = r["diameter_m"][()] * 1e3
            sigma = r["crushing_strength_mpa"][()]
            failed = r["failed_by_drop"][()] == 1
            peak = r["displacement_at_peak_m"][()] * 1e3
            has_breaks = "break_offsets" in r
            if has_breaks:
                off = r["break_offsets"][()]
                bz = r["break_z_m"][()] * 1e3
                bt = r["break_tension"][()]
            # Sweep points of one loading differ only in diameter: group by label minus the size.
            groups = {}
            for k in range(len(sp)):
                label = label_of(f, int(sp[k]))
                key = ", ".join(p for p in label.split(", ") if not p.startswith("d=") and "diameter" not in p)
                groups.setdefault(key, []).append(k)
            for key, rows in groups.items():
                rows = sorted(rows, key=lambda k: d[k])
                ok = [k for k in rows if failed[k]]
                b, hw = slope(d[ok], sigma[ok])
                for i, k in enumerate(rows):
                    first = "-"
                    tension = "-"
                    o0, o1 = (int(off[k]), int(off[k + 1])) if has_breaks else (0, 0)
                    if o1 > o0:
                        m = max(1, (o1 - o0) // 20)
                        z = np.abs(bz[o0:o0 + m]) / (0.5 * d[k])
                        first = f"{z.mean():.2f} (of {m})"
                        tension = f"{100 * bt[o0:o0 + m].mean():.0f} %"
                    s = f"{sigma[k]:.2f}" if failed[k] else f"({sigma[k]:.2f}, no failure)"
                    tail = (f"{b:+.3f} ± {hw:.3f}" if math.isfinite(hw) else f"{b:+.3f}") if i == 0 else ""
                    print(f"| {path.rsplit('/', 1)[-1] if i == 0 else ''} | {key if i == 0 else ''} | {d[k]:.2f} | "
                          f"{s} | {peak[k] / d[k]:.4f} | {first} | {tension} | {tail} |")


if __name__ == "__main__":
    main(sys.argv[1:])
