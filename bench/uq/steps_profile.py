#!/usr/bin/env python3
"""Where a crush's steps go, and what deciding failure sooner would change, from the curves
stored in results files (no crush is run).

    /usr/bin/python3 bench/uq/steps_profile.py FILE.h5 [FILE.h5 ...]

The plate moves at a constant speed, so a share of the plate travel is the same share of the
steps. Per size: the travel to the first bond break (files with breaks), to half the peak
force, and to the peak, over the travel at the end. Then, for a failure decided at a drop to
0.6-0.9 of the running maximum instead of 0.5, the peak each crush would have reported (from
its 200-point curve) and the travel it would have needed. A drop before any bond breaks (a
start-up spike of the first plate contacts, which the engine passes) is left out.
"""
import sys

try:
    import h5py
    import numpy as np
except ImportError as e:  # Debian's python3-h5py and python3-numpy
    sys.exit(f"steps_profile.py: {e} (apt-get install python3-h5py python3-numpy)")

FRACTIONS = (0.5, 0.6, 0.7, 0.8, 0.9)


def decided(d, f, arm, fraction):
    """(running maximum, index) where the force first falls below fraction x its maximum."""
    run = 0.0
    for k in range(len(f)):
        if d[k] > arm and f[k] > run:
            run = f[k]
        if d[k] > arm and f[k] < fraction * run:
            return run, k
    return run, len(f) - 1


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    phases, rows = {}, []
    for path in sys.argv[1:]:
        with h5py.File(path, "r", swmr=True) as fh:
            r = fh["realizations"]
            n = int(r.attrs["count"]) if "count" in r.attrs else len(r["steps"])
            co = r["curve_offsets"][: n + 1]
            disp, force = r["curve_displacement_m"][:], r["curve_force_n"][:]
            bo, bs = r["break_offsets"][: n + 1], r["break_step"][:]
            peak, steps = r["crushing_force_n"][:n], r["steps"][:n]
            failed, dia = r["failed_by_drop"][:n], r["diameter_m"][:n]
            at_peak = r["displacement_at_peak_m"][:n]
            for i in range(n):
                d, f = disp[co[i]:co[i + 1]], force[co[i]:co[i + 1]]
                if len(d) < 2 or not failed[i]:
                    continue
                first = bs[bo[i]] / steps[i] if bo[i + 1] > bo[i] else np.nan
                half = d[np.argmax(f > 0.5 * f.max())] / d[-1]
                phases.setdefault(round(dia[i] * 1e3, 3), []).append((first, half, at_peak[i] / d[-1]))
                res = [decided(d, f, 0.002 * dia[i], x) for x in FRACTIONS]
                if res[0][0] > 0.9 * peak[i]:  # the sampled curve holds the peak
                    rows.append([(m / res[0][0], d[k] / d[res[0][1]]) for m, k in res])
    print("| d (mm) | crushes | first break / end | F > Fmax/2 / end | peak / end |")
    print("|---|---|---|---|---|")
    for dmm in sorted(phases):
        a = np.array(phases[dmm])
        first = f"{np.nanmean(a[:, 0]):.2f}" if np.isfinite(a[:, 0]).any() else "-"
        print(f"| {dmm:g} | {len(a)} | {first} | {a[:, 1].mean():.2f} | {a[:, 2].mean():.2f} |")
    print()
    print("| failure at a drop to | crushes | peaks changed | mean peak ratio | largest change | travel ratio |")
    print("|---|---|---|---|---|---|")
    for j, x in enumerate(FRACTIONS):
        ratio = np.array([r[j][0] for r in rows])
        travel = np.array([r[j][1] for r in rows])
        real = ratio > 0.3  # below: a drop before any break, which the engine passes
        print(f"| {x:.1f} Fmax | {real.sum()} | {(ratio[real] < 0.9999).mean():.1%} | "
              f"{ratio[real].mean():.4f} | {1 - ratio[real].min():.1%} | {travel[real].mean():.3f} |")


if __name__ == "__main__":
    main()
