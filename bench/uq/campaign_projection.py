#!/usr/bin/python3
"""The campaign's wall time on this machine from its crushes and the engine's speed.

The campaign's results files record every crush's steps. The engine's cost per step at each
particle size comes from bench_dem on this machine (a crush of that size for --steps steps,
one thread); the cost per step does not depend on the bond parameters or the field. The
projection is the sum over the sizes of (steps crushed) x (seconds per step) over the
threads, as the campaign runs one crush per thread. Two crushes at once ran 1.27 times slower
than one alone on a Zen 5 (the size-effect study end to end, docs/accuracy.md): the projection
is that of one crush per core with nothing beside it. Crushes copied between the files (study.reuse) are counted once. Not counted:
the packing (cached), the field set-up per SOF and the control variate's field draws (about
2,000 draws per cell, docs/accuracy.md), so the projection is a lower bound by those.

    /usr/bin/python3 bench/uq/campaign_projection.py [--bench build/bench/dem/bench_dem]
        [--steps 10000] [--threads 2] results/size_effect.h5 results/cov_sweep.h5 results/sof_sweep.h5
"""
import argparse
import collections
import re
import subprocess

import h5py


def bench_seconds_per_step(bench, sizes, steps):
    out = subprocess.run([bench, "--sizes", ",".join(f"{d:g}" for d in sizes), "--max-steps",
                          str(steps)], capture_output=True, text=True, check=True).stdout
    rates = {}
    for line in out.splitlines():
        cols = line.split()
        if len(cols) > 9 and re.fullmatch(r"\d+\.\d+", cols[0]) and cols[4].isdigit():
            d, balls, steps_run, cpu = float(cols[0]), int(cols[1]), int(cols[4]), float(cols[7])
            rates[round(d, 2)] = (cpu / steps_run, balls, float(cols[8]))
    return rates, out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("files", nargs="+")
    ap.add_argument("--bench", default="build/bench/dem/bench_dem")
    ap.add_argument("--steps", type=int, default=10000)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    seen = set()
    steps = collections.Counter()
    crushes = collections.Counter()
    recorded = 0.0
    for name in a.files:
        with h5py.File(name, "r") as f:
            r = f["realizations"]
            for seed, d, sigma, n, wall in zip(r["seed"][:], r["diameter_m"][:],
                                              r["crushing_strength_mpa"][:], r["steps"][:],
                                              r["wall_seconds"][:]):
                key = (int(seed), float(d), float(sigma), int(n))
                if key in seen:
                    continue
                seen.add(key)
                dm = round(float(d) * 1e3, 2)
                steps[dm] += int(n)
                crushes[dm] += 1
                recorded += float(wall)
    rates, _ = bench_seconds_per_step(a.bench, sorted(steps), a.steps)
    total = 0.0
    print("| d (mm) | crushes | steps | bench_dem M ball-steps/CPU-s | s per step | projected crush seconds |")
    print("|---|---|---|---|---|---|")
    for d in sorted(steps):
        s_per_step, balls, rate = rates[d]
        sec = steps[d] * s_per_step
        total += sec
        print(f"| {d:g} | {crushes[d]} | {steps[d]:,} | {rate:.2f} | {s_per_step * 1e3:.3f} ms | {sec:,.0f} |")
    print(f"\n{sum(crushes.values())} crushes, {sum(steps.values()):,} steps; projected wall time on "
          f"{a.threads} threads: {total / a.threads:,.0f} s ({total / a.threads / 3600:.2f} h); the "
          f"files record {recorded:,.0f} crush seconds ({recorded / a.threads / 3600:.2f} h on "
          f"{a.threads} threads) for the same crushes")


if __name__ == "__main__":
    main()
