#!/usr/bin/python3
"""Replays a finished study's crushes on N threads in two start orders, from the seconds each
crush took (realizations/wall_seconds), to measure what the order costs in wall time.

The runner's passes end at the checkpoints of the sequential rule (N = 8 and 12 in the
campaign): a pass starts when the last one has ended, and within a pass every thread takes the
next crush as soon as it is free. The replay does the same with the recorded seconds:

  before: realization by realization, the cells in the study's order;
  now:    realization by realization, the largest particle first (uq/run/runner.cpp).

    /usr/bin/python3 scripts/schedule_replay.py results/rerun/cov_sweep.h5
    /usr/bin/python3 scripts/schedule_replay.py results/rerun/sof_sweep.h5 --skip 16,17,18,19

--skip leaves out sweep points whose crushes the run copied from another file (study.reuse)
rather than ran.
"""
import argparse
import heapq

import h5py


def makespan(seconds, threads):
    free = [0.0] * threads
    for s in seconds:
        heapq.heappush(free, heapq.heappop(free) + s)
    return max(free)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("results")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--checkpoints", default="8,12", help="the passes' ends (default 8,12)")
    ap.add_argument("--skip", default="", help="sweep points to leave out, comma-separated")
    a = ap.parse_args()
    skip = {int(x) for x in a.skip.split(",") if x}
    r = h5py.File(a.results, "r")["realizations"]
    crush = {}
    for point, real, sec, d in zip(r["sweep_point"][:], r["realization"][:], r["wall_seconds"][:],
                                   r["diameter_m"][:]):
        if int(point) not in skip:
            crush[(int(point), int(real))] = (float(sec), float(d))
    if not crush:
        raise SystemExit(f"{a.results}: no crushes left to replay")
    cells = sorted({c for c, _ in crush})
    ends = [int(x) for x in a.checkpoints.split(",")]
    starts = [0] + ends[:-1]
    total = {"before": 0.0, "now": 0.0}
    print(f"{a.results}: {len(crush)} crushes on {a.threads} threads")
    print(f"{'pass':>10} {'crushes':>8} {'ideal s':>9} {'before s':>9} {'now s':>9}")
    for lo, hi in zip(starts, ends):
        units = [(real, c) for real in range(lo, hi) for c in cells if (c, real) in crush]
        if not units:
            continue
        before = [crush[(c, real)][0] for real, c in units]
        now = [crush[(c, real)][0]
               for real, c in sorted(units, key=lambda u: (u[0], -crush[(u[1], u[0])][1]))]
        mb, mn = makespan(before, a.threads), makespan(now, a.threads)
        total["before"] += mb
        total["now"] += mn
        print(f"{f'r{lo}-{hi - 1}':>10} {len(units):>8} {sum(before) / a.threads:>9.0f} "
              f"{mb:>9.0f} {mn:>9.0f}")
    print(f"{'all':>10} {len(crush):>8} {sum(s for s, _ in crush.values()) / a.threads:>9.0f} "
          f"{total['before']:>9.0f} {total['now']:>9.0f}   saved {total['before'] - total['now']:.0f} s")


if __name__ == "__main__":
    main()
