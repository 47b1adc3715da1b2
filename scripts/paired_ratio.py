#!/usr/bin/python3
"""The same crushes at two settings, compared pair by pair: per cell, sigma(B) / sigma(A).

A and B are rftdem results files of studies that differ in a numerical setting (a time step, a
plate speed) but share the seed, so realization i of a cell sees the same field in both. Cells
are matched by their coordinates (sweep values and size), realizations by their index. Per
cell: the number of pairs, the geometric mean of the ratio with its 95 % t interval (over the
pairs' ln ratios), the largest single change, and the mean steps and crush seconds of each.

    /usr/bin/python3 scripts/paired_ratio.py results/reference_safety_1.0/cov_sweep.h5 \\
        results/cov_sweep.h5

Prints a Markdown table. Reads files still being written, and files a killed writer left
flagged (through a copy).
"""
import math
import os
import shutil
import subprocess
import sys
import tempfile

try:
    import h5py
    import numpy as np
except ImportError as e:  # Debian's python3 has them (scripts/setup.sh installs python3-h5py)
    sys.exit(f"{e}: run this with Debian's /usr/bin/python3")

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "python", "scripts"))
from student_t import t975  # noqa: E402


def read(path):
    """{(coordinates...): {realization: (sigma, steps, seconds)}} and the coordinate names."""
    def load(f):
        g = f["realizations"]
        names = sorted(g["coordinates"].keys())
        coords = [np.round(g["coordinates"][n][:], 9) for n in names]
        cells = {}
        for i, r in enumerate(g["realization"][:]):
            key = tuple(float(c[i]) for c in coords)
            cells.setdefault(key, {})[int(r)] = (float(g["crushing_strength_mpa"][i]),
                                                 float(g["steps"][i]),
                                                 float(g["wall_seconds"][i]))
        return names, cells
    try:
        with h5py.File(path, "r", swmr=True) as f:
            return load(f)
    except OSError:
        # A file a killed writer left flagged for writing: read a cleared copy.
        with tempfile.TemporaryDirectory() as tmp:
            copy = os.path.join(tmp, "copy.h5")
            shutil.copyfile(path, copy)
            subprocess.run(["h5clear", "-s", copy], check=True)
            with h5py.File(copy, "r") as f:
                return load(f)


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    names_a, a = read(sys.argv[1])
    names_b, b = read(sys.argv[2])
    if names_a != names_b:
        sys.exit(f"the files' cells have different coordinates: {names_a} against {names_b}")
    print(f"sigma({os.path.relpath(sys.argv[2])}) / sigma({os.path.relpath(sys.argv[1])}), "
          "paired by realization\n")
    print("| cell | pairs | ratio [95 %] | largest single change | steps A / B | "
          "s per crush A / B |")
    print("|---|---|---|---|---|---|")
    all_logs = []
    for key in sorted(set(a) & set(b)):
        common = sorted(set(a[key]) & set(b[key]))
        if not common:
            continue
        logs = np.array([math.log(b[key][r][0] / a[key][r][0]) for r in common])
        all_logs += list(logs)
        label = ", ".join(f"{n}={v:g}" for n, v in zip(names_a, key))
        n = len(logs)
        if n >= 2:
            half = t975(n - 1) * logs.std(ddof=1) / math.sqrt(n)
            ratio = (f"{math.exp(logs.mean()):.3f} [{math.exp(logs.mean() - half):.3f}, "
                     f"{math.exp(logs.mean() + half):.3f}]")
        else:
            ratio = f"{math.exp(logs.mean()):.3f}"
        steps = [np.mean([c[r][1] for r in common]) for c in (a[key], b[key])]
        secs = [np.mean([c[r][2] for r in common]) for c in (a[key], b[key])]
        print(f"| {label} | {n} | {ratio} | {100 * np.abs(np.expm1(logs)).max():.1f} % | "
              f"{steps[0]:.0f} / {steps[1]:.0f} | {secs[0]:.1f} / {secs[1]:.1f} |")
    if len(all_logs) >= 2:
        logs = np.array(all_logs)
        half = t975(len(logs) - 1) * logs.std(ddof=1) / math.sqrt(len(logs))
        print(f"| all cells | {len(logs)} | {math.exp(logs.mean()):.3f} "
              f"[{math.exp(logs.mean() - half):.3f}, {math.exp(logs.mean() + half):.3f}] | "
              f"{100 * np.abs(np.expm1(logs)).max():.1f} % | | |")


if __name__ == "__main__":
    main()
