#!/usr/bin/env bash
# A Debug build with AddressSanitizer and UndefinedBehaviorSanitizer in ./build-asan,
# running the DEM verification tests (contact laws, bonds, integrator, packing, crush),
# the study-file, statistics, results-store and calibration tests and the end-to-end
# kill/resume run (which goes through the DEM, the field and the store).
set -euo pipefail
cd "$(dirname "$0")/.."
export RFTDEM_BUILD_DIR=build-asan
if [ ! -f build-asan/CMakeCache.txt ]; then
  cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Debug -DRFTDEM_SANITIZE=ON -DRFTDEM_NATIVE=OFF
fi
cmake --build build-asan -j 2 --target rftdem test_study test_uq test_sections test_calibration test_dem
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
# run:faults preloads a fault injector, which cannot come before the sanitizers' runtime;
# run:damaged_files (600 reads of damaged files, minutes under the sanitizers) exercises
# libhdf5, which is not instrumented, through the probe that run:resume_after_kill also runs.
# run:sequential crushes about 120 tiny particles, minutes under the sanitizers; the code it
# adds over run:report_formats (the checkpoint loop) is covered by the fast pass.
# run:science_regression crushes four full-size particles (a quarter of an hour under the
# sanitizers) through code the other runs cover; run:bond_laws (16 tiny crushes, 4 minutes
# under the sanitizers) adds a law whose kernel the unit tests cover in test_dem;
# run:control_variate (7.5 min under the sanitizers: a thousand field draws per cell) runs
# code that test_uq's control-variate cases cover there. run:mapping_sof (96 tiny crushes, 8
# minutes under the sanitizers) checks a Python script against the runner's summary, which
# run:report_formats and test_uq cover there. Two of test_uq's control-variate cases measure
# interval coverage over many replicates (4 and 1.3 minutes under the sanitizers: 150 fits of
# 300 bootstrap resamples, 3000 regression fits); the same fitting code runs here in the cases
# that fall back and that check consistency, and the coverage itself is the Release run's.
ctest --test-dir build-asan --output-on-failure -j 2 -L "app|uq|calibration|dem" -LE "slow|mpi|plot" \
  -E "^studies:|^run:faults$|^run:damaged_files$|^run:sequential$|^run:science_regression$|^run:bond_laws$|^run:control_variate$|^run:mapping_sof$|^test_uq:control variate: bootstrap intervals cover|^test_uq:control variate of a mean: t intervals that cover"
