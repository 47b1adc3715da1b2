#!/usr/bin/env python3
"""Projects a study's parallel efficiency to many MPI ranks from measured crush lengths and
the measured cost of the coordinator's commits.

    /usr/bin/python3 bench/uq/scale_projection.py FILE.h5 [FILE.h5 ...]
        [--sync-ms 2.2] [--row-ms 0.45] [--ranks 1,2,...] [--scale 1,50]

The crushes are those of the files (their wall seconds and sizes); --scale k replicates each
cell's crushes k times (a study with k times the realizations). Each rank runs its share as
the runner deals it (the units in the runner's order, realization by realization and the largest
particle first, dealt round-robin: unit i to rank i mod R), one crush at a time. Rank 0 stores
what has arrived in one commit that costs sync + rows x row (bench/uq/store_append measures
both: batch 1 gives sync + row, a large batch gives row). The table gives, per rank count, the
makespan of the crushes, the coordinator's busy share and its lag behind the last crush, and the
efficiency (the crushes' seconds over ranks x wall time).
"""
import argparse
import heapq
import sys

try:
    import h5py
    import numpy as np
except ImportError as e:  # Debian's python3-h5py and python3-numpy
    sys.exit(f"scale_projection.py: {e} (apt-get install python3-h5py python3-numpy)")


def units(paths):
    """(realization, diameter, cell key, seconds) of every stored crush of the files."""
    out = []
    for f_index, path in enumerate(paths):
        with h5py.File(path, "r", swmr=True) as f:
            r = f["realizations"]
            n = int(r.attrs["count"]) if "count" in r.attrs else len(r["wall_seconds"])
            for i in range(n):
                out.append((int(r["realization"][i]), float(r["diameter_m"][i]),
                            (f_index, int(r["sweep_point"][i])), float(r["wall_seconds"][i])))
    return out


def replicate(base, k, rng):
    """k times the realizations: each cell's crush lengths resampled for the new ones."""
    if k == 1:
        return base
    by_cell = {}
    for real, d, cell, s in base:
        by_cell.setdefault(cell, []).append((real, d, s))
    out = []
    for cell, rows in by_cell.items():
        n = max(r for r, _, _ in rows) + 1
        seconds = np.array([s for _, _, s in rows])
        d = rows[0][1]
        for real in range(n * k):
            out.append((real, d, cell, float(rng.choice(seconds))))
    return out


def simulate(study, ranks, sync_s, row_s, deal):
    # The runner's order: realization by realization, the largest particle first.
    order = sorted(study, key=lambda u: (u[0], -u[1], u[2]))
    finish = []
    clock = [0.0] * ranks
    if deal == "round_robin":  # unit i to rank i mod R
        for i, u in enumerate(order):
            k = i % ranks
            clock[k] += u[3]
            finish.append(clock[k])
    elif deal == "dynamic":  # each unit to the first rank free (a shared counter of units)
        heap = [(0.0, k) for k in range(ranks)]
        for u in order:
            t, k = heapq.heappop(heap)
            clock[k] = t + u[3]
            finish.append(clock[k])
            heapq.heappush(heap, (clock[k], k))
    else:  # each unit to the rank with the least estimated work so far (a crush costs ~d^4)
        heap = [(0.0, k) for k in range(ranks)]
        for u in order:
            estimate, k = heapq.heappop(heap)
            heapq.heappush(heap, (estimate + (u[1] * 1e3) ** 4, k))
            clock[k] += u[3]
            finish.append(clock[k])
    finish.sort()
    makespan = max(clock)
    # Rank 0's commits: what has arrived while it synced is stored in the next commit.
    t, i, busy, commits = 0.0, 0, 0.0, 0
    while i < len(finish):
        t = max(t, finish[i])
        j = i
        while j < len(finish) and finish[j] <= t:
            j += 1
        cost = sync_s + (j - i) * row_s
        t += cost
        busy += cost
        commits += 1
        i = j
    work = sum(u[3] for u in study)
    wall = max(t, makespan)
    return makespan, busy / wall, t - finish[-1], work / (ranks * wall), commits


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("files", nargs="+")
    ap.add_argument("--sync-ms", type=float, default=2.2, help="one commit's syncs (ms)")
    ap.add_argument("--row-ms", type=float, default=0.45, help="writing one record (ms)")
    ap.add_argument("--ranks", default="1,2,8,32,128,512,2048,10000")
    ap.add_argument("--scale", default="1,50")
    ap.add_argument("--deal", default="round_robin,cost,dynamic",
                    help="how units are dealt to ranks: round_robin (i mod R), cost (d^4 balance), "
                         "dynamic (the next unit to the first rank free)")
    args = ap.parse_args()
    base = units(args.files)
    if not base:
        sys.exit("scale_projection.py: no stored crushes in " + ", ".join(args.files))
    rng = np.random.default_rng(1)
    print(f"crushes: {len(base)} from {', '.join(args.files)}; "
          f"{sum(u[3] for u in base) / 3600:.2f} core-hours, longest {max(u[3] for u in base):.0f} s; "
          f"commit = {args.sync_ms} ms + {args.row_ms} ms per record\n")
    print("| realizations x | crushes | ranks | dealt | makespan s | rank 0 busy | rank 0 lag s | commits | efficiency |")
    print("|---|---|---|---|---|---|---|---|---|")
    for k in (int(x) for x in args.scale.split(",")):
        study = replicate(base, k, rng)
        for r in (int(x) for x in args.ranks.split(",")):
            for deal in args.deal.split(","):
                makespan, busy, lag, eff, commits = simulate(study, r, args.sync_ms / 1e3,
                                                             args.row_ms / 1e3, deal)
                print(f"| {k} | {len(study)} | {r} | {deal} | {makespan:.0f} | {busy:.1%} | "
                      f"{lag:.3f} | {commits} | {eff:.3f} |")


if __name__ == "__main__":
    main()
