#!/usr/bin/env bash
# Interleaved speed comparison of rftdem's DEM engine against YADE 2023.02a (optional: not
# part of the build or the CI; YADE is not a dependency).
#
#   bench/dem/vs_yade.sh [PAIRS [STEPS [VELOCITY_M_PER_S]]]     (defaults 3, 15000, 0.5)
#
# Needs the Release build's build/bench/dem/bench_dem, /usr/bin/python3 and YADE:
#   apt-get install -y yade        (Debian 12: yade 2023.02a-1)
# Run from anywhere; it works in the repository root (bench_dem's packing-cache/).
#
# What is compared: the cost of one time step of a bonded-particle crush, in million
# ball-steps per CPU-second, for rftdem's 1.18 mm particle (3,030 balls, 11,083 bonds)
# between two plates, the top one moving down at VELOCITY.
#   A = YADE: bench/dem/yade_crush.py (CohFrictMat spheres, Law2_ScGeom6D_CohFrictPhys_
#       CohesionMoment with bending and twisting moments, box plates, local damping 0.5,
#       fixed time step 2.9e-8 s: the baseline of ../shared/docs/BASELINES.md).
#   B = rftdem: bench_dem --sizes 1.18 --max-steps STEPS --velocity VELOCITY (PFC parallel
#       bonds, local damping 0.5, its own time step, 7.9e-9 s).
# Why it is fair:
#   - the same balls: the centres and radii are bench_dem's own 1.18 mm particle, exported
#     through its --vtk output, and YADE bonds them by bench_dem's criterion (every pair
#     closer than 1.05 (r1 + r2)), which gives the same 11,083 bonds (the script checks);
#   - the same number of steps, and in both windows (almost) no bond breaks: a speed test of
#     an intact bonded assembly; the cost per step does not depend on the time step's size;
#   - one core: both are pinned to core 0 (taskset, if present) with one thread each
#     (OMP_NUM_THREADS=1, yade -j1; bench_dem is single-threaded);
#   - CPU seconds, of the step loop only: YADE's time.process_time() around O.run(STEPS);
#     bench_dem's CPU time of its crush() call (the step loop plus ~0.03 s of scene set-up,
#     which counts against rftdem), neither counts Python start-up, file reading or YADE's
#     scene build;
#   - interleaved A B A B ...: on a shared machine the speed drifts by tens of per cent from
#     minute to minute; the ratio within a pair, and its median over the pairs, does not.
# The physics is not the same (YADE's cohesive-frictional law is not PFC's parallel bond,
# its stiffnesses and time step differ), so the forces are not compared, only the cost.
set -euo pipefail

pairs=${1:-3}
steps=${2:-15000}
velocity=${3:-0.5}
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
cd "$root"
bench=${BENCH_DEM:-build/bench/dem/bench_dem}
yade_bin=${YADE:-yade}

if ! command -v "$yade_bin" >/dev/null 2>&1; then
    echo "vs_yade.sh: YADE not found. Install it with: apt-get install -y yade" \
         "(Debian 12: 2023.02a-1). This benchmark is optional." >&2
    exit 1
fi
if [ ! -x "$bench" ]; then
    echo "vs_yade.sh: $bench not found: build the project (Release) first." >&2
    exit 1
fi
pin=()
if command -v taskset >/dev/null 2>&1; then pin=(taskset -c 0); fi

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# The 1.18 mm particle's balls as "x y z r" lines (m): bench_dem's VTK moment at zero plate
# travel, each centre taken back by its displacement_m (one step's) to the start.
"$bench" --sizes 1.18 --max-steps 1 --vtk "$work/vtk" >"$work/export.log" 2>&1 ||
    { cat "$work/export.log" >&2; exit 1; }
/usr/bin/python3 - "$work/vtk/balls_d0.0000.vtp" "$work/balls.txt" <<'EOF'
import re, struct, sys, zlib
raw = open(sys.argv[1], 'rb').read()
head, _, rest = raw.partition(b'<AppendedData encoding="raw">')
blob = rest[rest.index(b'_') + 1:]
def array(name):  # a Float64 array in VTK's zlib block format (UInt64 headers)
    label = b' Name="%s"' % name.encode() if name else b''
    m = re.search(b'<DataArray type="Float64"' + label +
                  b' NumberOfComponents="\\d+" format="appended" offset="(\\d+)"', head)
    at = int(m.group(1))
    blocks = struct.unpack_from('<Q', blob, at)[0]
    p, data = at + 24 + 8 * blocks, b''
    for size in struct.unpack_from('<%dQ' % blocks, blob, at + 24):
        data += zlib.decompress(blob[p:p + size])
        p += size
    return struct.unpack('<%dd' % (len(data) // 8), data)
pos, rad, disp = array(''), array('radius_m'), array('displacement_m')
with open(sys.argv[2], 'w') as out:
    for i, r in enumerate(rad):
        c = [pos[3 * i + k] - disp[3 * i + k] for k in range(3)]
        out.write('%.17g %.17g %.17g %.17g\n' % (c[0], c[1], c[2], r))
EOF

echo "vs_yade.sh: $(date -u '+%Y-%m-%d %H:%M UTC'), $(lscpu | sed -n 's/^Model name: *//p' | head -1)," \
     "$(nproc) cores; $pairs pairs of $steps steps at $velocity m/s, pinned: ${pin[*]:-no}"
echo "uptime at start: $(uptime)"

rates_a=() rates_b=()
for ((i = 1; i <= pairs; ++i)); do
    OMP_NUM_THREADS=1 "${pin[@]}" "$yade_bin" -n -x -j1 bench/dem/yade_crush.py \
        "$work/balls.txt" "$steps" "$velocity" >"$work/a$i.log" 2>&1 ||
        { tail -20 "$work/a$i.log" >&2; exit 1; }
    line=$(grep '^YADE_RESULT' "$work/a$i.log") || { tail -20 "$work/a$i.log" >&2; exit 1; }
    field() { sed -n "s/.* $1=\([^ ]*\).*/\1/p" <<<"$line"; }
    rates_a+=("$(field mball_steps_per_cpu_s)")
    echo "  A$i yade:   balls $(field balls), bonds $(field bonds) ($(field bonds_intact_end) intact" \
         "at the end), $(field steps) steps, $(field cpu_s) CPU-s, plate force $(field plate_force_n) N"

    OMP_NUM_THREADS=1 "${pin[@]}" "$bench" --sizes 1.18 --max-steps "$steps" \
        --velocity "$velocity" >"$work/b$i.log" 2>&1 || { tail -20 "$work/b$i.log" >&2; exit 1; }
    row=$(awk '$1 == "1.18" && NF > 10' "$work/b$i.log")
    read -r _ b_balls b_bonds _ b_steps _ b_force b_cpu b_rate b_broken _ <<<"$row"
    rates_b+=("$b_rate")
    echo "  B$i rftdem: balls $b_balls, bonds $b_bonds ($b_broken broken), $b_steps steps," \
         "$b_cpu CPU-s, plate force $b_force N"
    if [ "$(field bonds)" != "$b_bonds" ] || [ "$b_steps" != "$steps" ]; then
        echo "vs_yade.sh: the two scenes differ (bonds $(field bonds) / $b_bonds, rftdem steps" \
             "$b_steps of $steps)" >&2
        exit 1
    fi
done
echo "uptime at end: $(uptime)"
echo

/usr/bin/python3 - "${rates_a[*]}" "${rates_b[*]}" <<'EOF'
import statistics, sys
a = [float(x) for x in sys.argv[1].split()]
b = [float(x) for x in sys.argv[2].split()]
print('| run | YADE M ball-steps/CPU-s | rftdem M ball-steps/CPU-s | ratio rftdem / YADE |')
print('|---|---|---|---|')
for i, (x, y) in enumerate(zip(a, b), 1):
    print('| %d | %.3f | %.2f | %.1f |' % (i, x, y, y / x))
print()
print('median ratio rftdem / YADE: %.1f (%d pairs)' % (statistics.median(y / x for x, y in zip(a, b)), len(a)))
EOF
