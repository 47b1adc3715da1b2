#!/usr/bin/env bash
# The readings of the bond law and the field, measured (docs/readings.md): studies/readings.toml
# once per variant, each with a few keys changed by --set, into results/readings/<variant>.h5.
# Every variant shares the study seed, so realization i sees the same field in all of them
# (paired crushes). A finished variant resumes with nothing to do; a stopped one goes on where
# it stopped, so the whole script can be run again after an interruption.
#
#   bash scripts/readings.sh [-j THREADS] [VARIANT ...]    # no VARIANT: all, in this order
#   /usr/bin/python3 scripts/readings_table.py results/readings   # the evidence table
set -euo pipefail
cd "$(dirname "$0")/.."
THREADS=2
if [ "${1:-}" = "-j" ]; then THREADS="$2"; shift 2; fi
R="${RFTDEM_BIN:-build/app/rftdem}"  # another binary: RFTDEM_BIN=...
STUDY=studies/readings.toml
OUT=results/readings
mkdir -p "$OUT"

ALL_FOURx184='bond.modulus_pa=1.288e9 bond.tensile_strength_pa=8.28e7 bond.cohesion_pa=8.28e7 bond.friction_angle_deg=55.2'
# variant | keys set on top of studies/readings.toml (space-separated key=value)
VARIANTS=(
  "peak|bond.shear_normal_stress=peak"
  "average|bond.shear_normal_stress=average"
  "strengths_only|field.properties=[\"tensile_strength\",\"cohesion\",\"friction_angle\"]"
  "random_direction|loading.random_orientation=true"
  "gap_0|specimen.bond_gap_ratio=0.0"
  "source_level|$ALL_FOURx184"
  "stiffness_distance|bond.stiffness_length=distance"
  "gap_0.02|specimen.bond_gap_ratio=0.02"
  "gap_0.1|specimen.bond_gap_ratio=0.1"
  "moment_half|bond.moment_contribution=0.5"
  "radius_half|bond.radius_multiplier=0.5"
  "homogeneous_average|field.cov=0.0 monte_carlo.realizations=1"
  "homogeneous_peak|field.cov=0.0 bond.shear_normal_stress=peak monte_carlo.realizations=1"
  "cov1|field.cov=1.0 monte_carlo.realizations=30"
  "cov1_half_speed|field.cov=1.0 loading.plate_velocity_m_per_s=0.1 monte_carlo.realizations=30"
  "balls_coarse|specimen.ball_count=8546 specimen.radius_min_mm=0.045 specimen.radius_max_mm=0.06 monte_carlo.realizations=30"
  "balls_fine|specimen.ball_count=68371 specimen.radius_min_mm=0.0225 specimen.radius_max_mm=0.03 monte_carlo.realizations=30"
  "d18|specimen.diameters_mm=[1.8] monte_carlo.realizations=30"
  "d18_half_speed|specimen.diameters_mm=[1.8] loading.plate_velocity_m_per_s=0.1 monte_carlo.realizations=30"
)

want=("$@")
for entry in "${VARIANTS[@]}"; do
  name="${entry%%|*}"
  keys="${entry#*|}"
  if [ ${#want[@]} -gt 0 ] && [[ ! " ${want[*]} " == *" $name "* ]]; then continue; fi
  args=()
  for kv in $keys; do args+=(--set "$kv"); done
  echo "== $name: $keys"
  "$R" run "$STUDY" -j "$THREADS" -o "$OUT/$name.h5" "${args[@]}"
done
