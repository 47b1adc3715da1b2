#!/usr/bin/python3
"""Damaged results files: a finished tiny run's file with one byte flipped, at every 64th byte
of the regions where its metadata lies (object headers, B-trees, heaps) and at a spread of
offsets in its raw data. `rftdem report` on each either reads it (exit 0: the flip hit bytes
nothing reads, or a value) or refuses it with one line naming the file (exit 1 or 2), never
a signal, never a hang; `rftdem run` given a sample of them as its output refuses or resumes
it, and never crashes either.
Usage: damaged_files.py BIN SRC WORK [STEP]   (a flip at every STEP-th byte; 64 by default)"""
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

BIN, SRC, WORK = (os.path.abspath(a) for a in sys.argv[1:4])
STEP = int(sys.argv[4]) if len(sys.argv) > 4 else 64  # every STEP-th byte of those regions
TIMEOUT = 200  # s: the probe stops a reader after 60 s; a hang is anything beyond
shutil.rmtree(WORK, ignore_errors=True)
os.makedirs(WORK)
shutil.copy(os.path.join(SRC, "studies", "tiny.toml"), WORK)
os.chdir(WORK)
subprocess.run([BIN, "-q", "run", "tiny.toml", "-j", "1", "-o", "good.h5"], check=True,
               stdout=subprocess.DEVNULL)
data = open("good.h5", "rb").read()


def metadata_ranges():
    """Where a results file keeps its metadata: the superblock and the object headers at its
    start, the chunk indexes and heaps written last at its end (the raw chunks in between)."""
    n = len(data)
    return [(0, min(n, 16384)), (max(0, n - 16384), n)]


offsets = set()
for lo, hi in metadata_ranges():
    offsets.update(range(lo, hi, STEP))
offsets.update(range(0, len(data), max(1, len(data) // 64)))  # raw data, a spread
offsets = sorted(offsets)

failures, refused, read_back, caught = [], 0, 0, 0
for off in offsets:
    damaged = bytearray(data)
    damaged[off] ^= 0x5A
    with open("damaged.h5", "wb") as f:
        f.write(damaged)
    try:
        p = subprocess.run([BIN, "report", "damaged.h5"], stdout=subprocess.DEVNULL,
                           stderr=subprocess.PIPE, text=True, timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        failures.append(f"byte {off}: report hung (> {TIMEOUT} s)")
        continue
    if p.returncode < 0 or p.returncode > 2:
        failures.append(f"byte {off}: report exit {p.returncode} (a crash): {p.stderr[-300:]}")
    elif p.returncode != 0:
        refused += 1
        caught += "crashed libhdf5" in p.stderr or "still reading" in p.stderr
        if "damaged.h5" not in p.stderr or len(p.stderr.strip().splitlines()) != 1:
            failures.append(f"byte {off}: report refused it without one line naming it: "
                            f"{p.stderr[-500:]}")
    else:
        read_back += 1

# The resume path (the run's own reader) on a sample of the damaged files.
for off in offsets[:: max(1, len(offsets) // 40)]:
    damaged = bytearray(data)
    damaged[off] ^= 0x5A
    for stale in ("resumed.h5", "resumed.h5.lock", "resumed.h5.tmp"):
        if os.path.exists(stale):
            os.remove(stale)
    with open("resumed.h5", "wb") as f:
        f.write(damaged)
    try:
        p = subprocess.run([BIN, "-q", "run", "tiny.toml", "-j", "1", "-o", "resumed.h5"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                           timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        failures.append(f"byte {off}: run on the damaged file hung")
        continue
    if p.returncode < 0 or p.returncode > 2:
        failures.append(f"byte {off}: run on the damaged file exit {p.returncode}: "
                        f"{p.stderr[-300:]}")

# A crafted row count (valid HDF5, an absurd count) is refused before anything is allocated.

for group, count in (("realizations", 10**15), ("realizations", 5), ("field_draws", 2**62)):
    shutil.copy("good.h5", "crafted.h5")
    with h5py.File("crafted.h5", "r+") as f:
        f[group].attrs["count"] = np.int64(count)
    p = subprocess.run([BIN, "report", "crafted.h5"], stdout=subprocess.DEVNULL,
                       stderr=subprocess.PIPE, text=True, timeout=TIMEOUT)
    if p.returncode not in (1, 2) or "exceeds what the file holds" not in p.stderr:
        failures.append(f"{group} count {count}: exit {p.returncode}, {p.stderr[-300:]}")

print(f"{len(offsets)} damaged files: {refused} refused ({caught} of them where libhdf5 itself "
      f"crashed or looped in the probe), {read_back} read; "
      f"{len(failures)} crashed, hung or refused without a message")
for f in failures[:40]:
    print("FAIL", f)
sys.exit(1 if failures else 0)
