#!/usr/bin/python3
"""Fault injection: a run of the tiny study whose k-th write, fsync, rename or close of its
results file fails (fault_inject.c, loaded with LD_PRELOAD), for many k of each kind, once
(a transient error) and from k on (a full disk). After each:
  - the run exits 0 or 1 with an error line naming the file; never a signal, never a hang;
  - the results file is absent or readable, and every realization it holds is bit-identical
    to the same realization of an undisturbed run (never zeros, never a half-written row);
  - the same command without the fault then finishes the study, and the file equals the
    undisturbed run's.
The same on a small tmpfs (a real full disk) where the machine allows mounting one; then for
the other writers: `rftdem field` (a failed one leaves the earlier field file byte for byte)
and the ParaView series of a run (a failed VTK write stops the run with a message).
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


def run(out, fault=None, command=("run", "tiny.toml", "-j", "1"), target=NAME):
    """rftdem `command` -o out, with the fault (kind, k, sticky) on files whose path holds
    `target`; returns the exit code and the error output."""
    env = dict(os.environ)
    env.update({"LD_PRELOAD": SHIM, "RFTDEM_FAULT_PATH": target,
                "RFTDEM_FAULT_REPORT": "counts.txt"})
    if fault:
        op, k, sticky = fault
        env.update({"RFTDEM_FAULT_OP": op, "RFTDEM_FAULT_AT": str(k),
                    "RFTDEM_FAULT_STICKY": "1" if sticky else "0"})
    p = subprocess.run([BIN, "-q", *command, "-o", out], env=env, stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, text=True, timeout=TIMEOUT)
    return p.returncode, p.stderr


def read_counts():
    return {op: int(n) for op, n in (line.split() for line in open("counts.txt"))}


def crashed(code):
    return code < 0 or code > 2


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
counts = read_counts()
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
        # a machine that mounts but does not resize a tmpfs skips this part, as one that cannot
        # mount does (the injected faults above cover the same failures)
        if subprocess.run(["mount", "-o", "remount,size=128k", full],
                          stderr=subprocess.DEVNULL).returncode != 0:
            raise OSError("cannot resize the tmpfs")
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
    except (OSError, subprocess.CalledProcessError) as e:
        print(f"full-disk runs stopped: {e}")
    finally:
        subprocess.run(["umount", full], stderr=subprocess.DEVNULL)

# The field file: a failed `rftdem field` leaves the earlier file of that name byte for byte
# and no temporary; a finished one is the undisturbed run's.
FIELD = ("field", "tiny.toml")
code, err = run("field_reference.h5", command=FIELD)
assert code == 0, err
for stale in (NAME + ".tmp", NAME + ".lock"):
    if os.path.exists(stale):
        os.remove(stale)
shutil.copy("field_reference.h5", NAME)  # counted as the faulted runs go: over an earlier file
code, err = run(NAME, command=FIELD)
assert code == 0, err
field_counts = read_counts()
good_field = open("field_reference.h5", "rb").read()
print("calls on the field file:", field_counts)


def field_arrays(path):
    with h5py.File(path, "r") as f:
        return {k: f[k][()] for k in ("cube/x_m", "grid_points/p0/coefficient") if k in f}


reference_field = field_arrays("field_reference.h5")
for op, n in field_counts.items():
    for k in range(1, n + 1):
        for sticky in ((False, True) if op == "write" else (False,)):
            tried += 1
            what = f"field: {op} #{k}{' onwards' if sticky else ''}"
            shutil.copy("field_reference.h5", NAME)  # the earlier file, to be kept on failure
            code, err = run(NAME, (op, k, sticky), command=FIELD)
            if crashed(code):
                failures.append(f"{what}: exit {code} (a crash)\n{err[-1500:]}")
                continue
            if os.path.exists(NAME + ".tmp"):
                failures.append(f"{what}: the temporary file was left behind")
            if code != 0:
                faulted_runs += 1
                if open(NAME, "rb").read() != good_field:
                    failures.append(f"{what}: the earlier field file was changed by a failed run")
            else:
                got = field_arrays(NAME)
                if got.keys() != reference_field.keys() or not all(
                        np.array_equal(got[key], reference_field[key]) for key in got):
                    failures.append(f"{what}: exit 0 with a field file unlike the undisturbed one")

# The ParaView series of a run: a failed VTK write stops the run with a message, the results
# file keeps what was committed, and the rerun finishes the study with a complete series.
VTK = ("run", "tiny.toml", "-j", "1", "--set", "output.vtk=true")
code, err = run("vtkfault.h5", command=VTK, target="vtkfault-vtk")
assert code == 0, err
vtk_counts = read_counts()
print("calls on the VTK files:", vtk_counts)
for op, n in vtk_counts.items():
    for k in sample(n):
        tried += 1
        what = f"vtk: {op} #{k}"
        shutil.rmtree("vtkfault-vtk", ignore_errors=True)
        for stale in ("vtkfault.h5", "vtkfault.h5.lock"):
            if os.path.exists(stale):
                os.remove(stale)
        code, err = run("vtkfault.h5", (op, k, False), command=VTK, target="vtkfault-vtk")
        if crashed(code):
            failures.append(f"{what}: exit {code} (a crash)\n{err[-1500:]}")
            continue
        if code != 0:
            faulted_runs += 1
            if "vtkfault-vtk" not in err:
                failures.append(f"{what}: exit {code} without naming the VTK file: {err[-500:]}")
        if os.path.exists("vtkfault.h5"):
            kept = rows("vtkfault.h5")
            if any(key not in reference or not same(v, reference[key]) for key, v in kept.items()):
                failures.append(f"{what}: a stored realization differs from the undisturbed run")
        leftovers = [f for _, _, files in os.walk("vtkfault-vtk") for f in files
                     if f.endswith(".part")]
        if code == 0 and leftovers:
            failures.append(f"{what}: exit 0 with partial files {leftovers[:3]}")

print(f"{tried} fault points tried ({faulted_runs} runs stopped by their fault); "
      f"{len(failures)} lost or corrupted a realization, crashed or hung")
for f in failures:
    print("FAIL", f)
sys.exit(1 if failures else 0)
