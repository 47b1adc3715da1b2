#!/usr/bin/env python3
"""Study throughput on this machine: realizations per hour and parallel efficiency.

Runs a study (default: studies/size_effect.toml cut to a few realizations per size) with
1 thread, 2 threads, and 1 and 2 MPI ranks, each into a fresh results file, and prints a
table of wall seconds, realizations per hour and efficiency against the serial run.

    python3 bench/uq/study_throughput.py [--study FILE] [--realizations N] [--bin PATH]
"""
import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

parser = argparse.ArgumentParser()
parser.add_argument("--study", default="studies/size_effect.toml")
parser.add_argument("--realizations", type=int, default=2)
parser.add_argument("--bin", default="build/app/rftdem")
parser.add_argument("--no-mpi", action="store_true")
args = parser.parse_args()

binary = os.path.abspath(args.bin)
work = tempfile.mkdtemp(prefix="rftdem-bench-")
text = open(args.study).read()
if "[monte_carlo]" in text:
    text = re.sub(r"realizations\s*=\s*\d+", f"realizations = {args.realizations}", text)
else:
    text += f"\n[monte_carlo]\nrealizations = {args.realizations}\n"
# A base study named relative to the original file must still be found from the copy.
text = re.sub(r'(base\s*=\s*")([^"/][^"]*)"',
              lambda m: m.group(1) + os.path.join(os.path.dirname(os.path.abspath(args.study)), m.group(2)) + '"', text)
study = os.path.join(work, "bench.toml")
open(study, "w").write(text)

env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
# Build (or load) the packing once, outside the timings.
subprocess.run([binary, "-q", "field", study, "--no-vtk", "-o", os.path.join(work, "warm.h5")],
               check=True, env=env, stdout=subprocess.DEVNULL)

def timed(label, cmd):
    out = os.path.join(work, label.replace(" ", "_") + ".h5")
    start = time.monotonic()
    proc = subprocess.run(cmd + ["-o", out], env=env, capture_output=True, text=True)
    wall = time.monotonic() - start
    if proc.returncode != 0:
        sys.exit(f"{label} failed:\n{proc.stderr}")
    m = re.search(r"(\d+) realization\(s\) run", proc.stdout)
    n = int(m.group(1)) if m else 0
    return wall, n

runs = [("1 thread", [binary, "-q", "run", study, "-j", "1"]),
        ("2 threads", [binary, "-q", "run", study, "-j", "2"])]
if not args.no_mpi and shutil.which("mpirun"):
    runs += [("1 MPI rank", ["mpirun", "--oversubscribe", "-np", "1", binary, "-q", "run", study, "-j", "1"]),
             ("2 MPI ranks", ["mpirun", "--oversubscribe", "-np", "2", binary, "-q", "run", study, "-j", "1"])]

print(f"study {args.study}, {args.realizations} realization(s) per cell, machine: {os.cpu_count()} cores")
print(f"{'configuration':<14} {'wall s':>9} {'realizations':>13} {'per hour':>10} {'efficiency':>11}")
base = {}
for label, cmd in runs:
    wall, n = timed(label, cmd)
    per_hour = n / wall * 3600 if wall > 0 else 0
    kind = "mpi" if "MPI" in label else "thr"
    workers = 2 if label.startswith("2") else 1
    if workers == 1:
        base[kind] = per_hour
    eff = per_hour / (workers * base[kind]) if base.get(kind) else float("nan")
    print(f"{label:<14} {wall:>9.1f} {n:>13} {per_hour:>10.1f} {eff:>11.2f}")
shutil.rmtree(work, ignore_errors=True)
