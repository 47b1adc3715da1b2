#!/usr/bin/python3
"""Fault injection: a run of the tiny study whose k-th write, fsync, rename or close of its
results file fails (fault_inject.c, loaded with LD_PRELOAD), for many k of each kind, once
(a transient error) and from k on (a full disk). After each:
  - the run exits 0 or 1 with an error line naming the file; never a signal, never a hang;
  - the results file is absent or readable, and every realization it holds is bit-identical
    to the same realization of an undisturbed run (never zeros, never a half-written row);
  - the same command without the fault then finishes the study, and the file equals the
    undisturbed run's.
Usage: faults.py BIN SRC WORK SHIM [all]   ("all": every k, not a sample)"""
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

BIN, SRC, WORK, SHIM = (os.path.abspath(a) for a in sys.argv[1:5])
EVERY = len(sys.argv) > 5 and sys.argv[5] == "all"
TIMEOUT = 120  # s; a tiny run takes about 1.5 s, a hang is far longer
NAME = "faulty.h5"

shutil.rmtree(WORK, ignore_errors=True)
os.makedirs(WORK)
shutil.copy(os.path.join(SRC, "studies", "tiny.toml"), WORK)
os.chdir(WORK)


def run(out, fault=None):
    env = dict(os.environ)
    env.update({"LD_PRELOAD": SHIM, "RFTDEM_FAULT_PATH": NAME, "RFTDEM_FAULT_REPORT": "counts.txt"})
    if fault:
        op, k, sticky = fault
        env.update({"RFTDEM_FAULT_OP": op, "RFTDEM_FAULT_AT": str(k),
                    "RFTDEM_FAULT_STICKY": "1" if sticky else "0"})
    p = subprocess.run([BIN, "-q", "run", "tiny.toml", "-j", "1", "-o", out], env=env,
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=TIMEOUT)
    return p.returncode, p.stderr


def rows(path):
    """The committed realizations of a results file: {(sweep_point, realization): values}."""
    try:
        f = h5py.File(path, "r")
    except OSError:
        f = h5py.File(path, "r", swmr=True)  # marked open for writing by a writer that died
    with f:
        g = f["realizations"]
        n = int(g.attrs["count"])
        co = g["curve_offsets"][: n + 1] if n else [0]
        bo = g["break_offsets"][: n + 1] if n else [0]
        out = {}
        for i in range(n):
            key = (int(g["sweep_point"][i]), int(g["realization"][i]))
            values = {c: g[c][i] for c in g if isinstance(g[c], h5py.Dataset)
                      and not c.startswith(("curve_", "break_")) and c != "wall_seconds"}
            values["curve"] = g["curve_force_n"][co[i]:co[i + 1]]
            values["breaks"] = g["break_step"][bo[i]:bo[i + 1]]
            out[key] = values
        return out


def same(a, b):
    return a.keys() == b.keys() and all(np.array_equal(a[c], b[c]) for c in a)


code, err = run("reference.h5")
assert code == 0, f"undisturbed run failed: {err}"
reference = rows("reference.h5")
assert len(reference) == 4, f"reference holds {len(reference)} realizations"
shutil.move("reference.h5", "reference_kept.h5")
# The counts of a complete run into a fresh file of the faulted name.
code, err = run(NAME)
assert code == 0, err
counts = {op: int(n) for op, n in (line.split() for line in open("counts.txt"))}
print("calls on the results file in a complete run:", counts)


def sample(n):
    if EVERY or n <= 24:
        return list(range(1, n + 1))
    # every call at the start (creation, the first appends), then spread to the last
    return sorted(set(list(range(1, 13)) + list(np.linspace(13, n, 12).astype(int))))


points = []
for op, n in counts.items():
    for k in sample(n):
        points.append((op, k, False))
        if op == "write":
            points.append((op, k, True))  # a full disk: this write and every later one fail

failures, tried, faulted_runs = [], 0, 0
for op, k, sticky in points:
    tried += 1
    for stale in (NAME, NAME + ".tmp", NAME + ".lock"):
        if os.path.exists(stale):
            os.remove(stale)
    what = f"{op} #{k}{' onwards' if sticky else ''}"
    try:
        code, err = run(NAME, (op, k, sticky))
    except subprocess.TimeoutExpired:
        failures.append(f"{what}: hung (> {TIMEOUT} s)")
        continue
    if code < 0 or code > 2:
        failures.append(f"{what}: exit {code} (a crash)\n{err[-2000:]}")
        continue
    if code != 0:
        faulted_runs += 1
        if NAME not in err or "error" not in err:
            failures.append(f"{what}: exit {code} without an error naming the file:\n{err[-800:]}")
    if os.path.exists(NAME):
        try:
            kept = rows(NAME)
        except Exception as e:  # noqa: BLE001 (any failure to read is the finding)
            failures.append(f"{what}: the file left behind is unreadable: {e}")
            continue
        for key, values in kept.items():
            if key not in reference or not same(values, reference[key]):
                failures.append(f"{what}: realization {key} differs from the undisturbed run's")
                break
    try:
        code, err = run(NAME)
    except subprocess.TimeoutExpired:
        failures.append(f"{what}: the resume hung")
        continue
    if code != 0:
        failures.append(f"{what}: the resume without the fault failed (exit {code}):\n{err[-800:]}")
        continue
    final = rows(NAME)
    if final.keys() != reference.keys() or not all(same(final[k], reference[k]) for k in final):
        failures.append(f"{what}: the resumed file differs from the undisturbed run")


# The same on a real full disk where the machine allows it (root may mount a small tmpfs): a
# run into a file system of each size, then the file system enlarged and the run repeated.
full = os.path.join(WORK, "full")
os.makedirs(full)
mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", full],
                         stderr=subprocess.DEVNULL).returncode == 0
if not mounted:
    print("full-disk runs skipped: cannot mount a tmpfs here")
else:
    try:
        for size_k in (64, 128, 256, 512, 700, 800, 1024, 1536):
            tried += 1
            out = os.path.join(full, NAME)
            for stale in (out, out + ".tmp", out + ".lock"):
                if os.path.exists(stale):
                    os.remove(stale)
            subprocess.run(["mount", "-o", f"remount,size={size_k}k", full], check=True)
            what = f"a {size_k} KiB disk"
            code, err = run(out)
            if code < 0 or code > 2:
                failures.append(f"{what}: exit {code} (a crash)\n{err[-2000:]}")
                continue
            if code != 0:
                faulted_runs += 1
            if os.path.exists(out):
                kept = rows(out)
                if any(key not in reference or not same(v, reference[key])
                       for key, v in kept.items()):
                    failures.append(f"{what}: a stored realization differs from the undisturbed run")
            subprocess.run(["mount", "-o", "remount,size=16m", full], check=True)
            code, err = run(out)
            final = rows(out) if code == 0 else {}
            if code != 0 or final.keys() != reference.keys() or not all(
                    same(final[k], reference[k]) for k in final):
                failures.append(f"{what}: the rerun on an enlarged disk did not finish the study "
                                f"as the undisturbed run (exit {code}): {err[-500:]}")
    finally:
        subprocess.run(["umount", full])

print(f"{tried} fault points tried ({faulted_runs} runs stopped by their fault); "
      f"{len(failures)} lost or corrupted a realization, crashed or hung")
for f in failures:
    print("FAIL", f)
sys.exit(1 if failures else 0)
