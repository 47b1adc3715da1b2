# The study-file parser and the command's user-facing behaviour.
rftdem_catch_test(test_study LABELS "fast;app" SOURCES test_study.cpp LINK calibration uq)

# The command itself: exit codes and messages for bad usage and bad study files.
set(RFTDEM_BIN $<TARGET_FILE:rftdem>)
set(BAD ${CMAKE_CURRENT_SOURCE_DIR}/bad_studies)
add_test(NAME cli:version COMMAND rftdem --version)
set_tests_properties(cli:version PROPERTIES LABELS "fast;app" PASS_REGULAR_EXPRESSION "rftdem [0-9]+\\.[0-9]+\\.[0-9]+ \\(git ")
add_test(NAME cli:help COMMAND rftdem --help)
set_tests_properties(cli:help PROPERTIES LABELS "fast;app" PASS_REGULAR_EXPRESSION "run.*calibrate.*field.*report")
# Exit code 2 for usage errors and for every bad study file, with the file named.
foreach(case unknown_key wrong_type out_of_range radii_swapped particle_too_big zero_realizations syntax)
  add_test(NAME cli:bad_${case} COMMAND ${CMAKE_COMMAND} -DBIN=${RFTDEM_BIN}
           "-DARGS=check;${BAD}/${case}.toml" -DEXPECT_CODE=2 "-DEXPECT_TEXT=${case}.toml:"
           -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
  set_tests_properties(cli:bad_${case} PROPERTIES LABELS "fast;app")
endforeach()
add_test(NAME cli:missing_file COMMAND ${CMAKE_COMMAND} -DBIN=${RFTDEM_BIN}
         "-DARGS=run;${BAD}/does_not_exist.toml" -DEXPECT_CODE=2 "-DEXPECT_TEXT=not found"
         -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
add_test(NAME cli:unknown_subcommand COMMAND ${CMAKE_COMMAND} -DBIN=${RFTDEM_BIN}
         "-DARGS=crush" -DEXPECT_CODE=2 "-DEXPECT_TEXT=Usage"
         -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
add_test(NAME cli:unknown_option COMMAND ${CMAKE_COMMAND} -DBIN=${RFTDEM_BIN}
         "-DARGS=run;--frobnicate;x.toml" -DEXPECT_CODE=2 "-DEXPECT_TEXT=frobnicate"
         -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
set_tests_properties(cli:missing_file cli:unknown_subcommand cli:unknown_option PROPERTIES LABELS "fast;app")

# rftdem_script_test(<name> <script> <labels> <timeout>): tests/app/<script>.sh with the rftdem
# binary, this folder and a work folder of its own under the build tree.
function(rftdem_script_test name script labels timeout)
  add_test(NAME ${name} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/${script}.sh
           $<TARGET_FILE:rftdem> ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/${script})
  # the analysis scripts take their statistics from the Python module of this build
  set_tests_properties(${name} PROPERTIES LABELS "${labels}" TIMEOUT ${timeout}
                       ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python")
endfunction()

# End to end: the whole pipeline on a tiny study.
rftdem_script_test(run:determinism determinism "mpi;app" 900)
rftdem_script_test(run:resume_after_kill resume "fast;app" 900)
# The VTK output reads back through VTK's legacy reader (ParaView's), arrays and all.
rftdem_script_test(run:vtk_readback vtk_readback "fast;app" 600)
rftdem_script_test(run:bond_laws bond_laws "fast;app" 600)
# Multi-fidelity Monte Carlo end to end: the low fidelity on the same fields, resumed, refused.
rftdem_script_test(run:multi_fidelity multi_fidelity "fast;app" 600)
# rftdem calibrate end to end on the tiny particle, from a folder where nothing exists yet.
rftdem_script_test(run:calibrate_tiny calibrate_tiny "fast;app;calibration" 600)
# Hostile paths and inputs: FIFOs, devices, links, missing folders, deep bases, line breaks.
rftdem_script_test(cli:hostile_paths hostile_paths "fast;app" 600)
# docs/schema.md's table is what `rftdem schema` prints.
add_test(NAME docs:schema COMMAND ${CMAKE_COMMAND} -DBIN=$<TARGET_FILE:rftdem>
         -DREADME=${PROJECT_SOURCE_DIR}/docs/schema.md -P ${CMAKE_CURRENT_SOURCE_DIR}/readme_schema.cmake)
set_tests_properties(docs:schema PROPERTIES LABELS "fast;app")
# The folders include one another one way only (DESIGN.md), and docs/structure.md draws that.
add_test(NAME docs:structure COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/structure.py --check)
set_tests_properties(docs:structure PROPERTIES LABELS "fast;app")
# Every study definition shipped in studies/ is valid as written.
file(GLOB shipped_studies ${PROJECT_SOURCE_DIR}/studies/*.toml)
foreach(study ${shipped_studies})
  get_filename_component(name ${study} NAME_WE)
  add_test(NAME studies:${name} COMMAND rftdem -q check ${study})
  set_tests_properties(studies:${name} PROPERTIES LABELS "fast")
endforeach()
# Input errors found at run time exit 2 as well: an output path that is a folder or a device,
# or a study file given as the results file (nothing is run, and no lock is left beside it).
foreach(target_case "folder;${CMAKE_CURRENT_BINARY_DIR}" "device;/dev/null" "study_file;${CMAKE_CURRENT_SOURCE_DIR}/studies/tiny.toml")
  list(GET target_case 0 name)
  list(GET target_case 1 target)
  add_test(NAME cli:bad_output_${name} COMMAND ${CMAKE_COMMAND} -DBIN=${RFTDEM_BIN}
           "-DARGS=run;${CMAKE_CURRENT_SOURCE_DIR}/studies/tiny.toml;--output;${target}" -DEXPECT_CODE=2
           "-DEXPECT_TEXT=${target}" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
  set_tests_properties(cli:bad_output_${name} PROPERTIES LABELS "fast;app")
endforeach()
# The stability matrix (bench/stability): one crush per stiff or extreme input, each asserting
# its outcome. The cases with ten times the steps (stiff springs, a slow plate) or the largest
# particle are labelled slow.
foreach(case base cov_0 cov_0.001 cov_1 cov_3 sof_5e-5 sof_5e-3 sof_0.05 bond_modulus_x0.01 stiffness_ratio_0.1
        stiffness_ratio_10 velocity_x10 friction_beyond_bound d_0.3mm dt_above_limit)
  add_test(NAME stability:${case} COMMAND stability_matrix --case ${case})
  set_tests_properties(stability:${case} PROPERTIES LABELS "fast;stability" TIMEOUT 600)
endforeach()
foreach(case bond_modulus_x100 ball_modulus_x100 velocity_x0.1 d_1.8mm)
  add_test(NAME stability:${case} COMMAND stability_matrix --case ${case})
  set_tests_properties(stability:${case} PROPERTIES LABELS "slow;stability" TIMEOUT 1800)
endforeach()
# Machine-readable reports and command-line overrides, end to end.
rftdem_script_test(run:report_formats report_formats "fast;app" 600)
rftdem_script_test(run:sequential sequential "fast;app" 900)
rftdem_script_test(run:control_variate control_variate "fast;app" 600)
# python/scripts/mapping_sof.py against the runner's own paired slope, and against itself.
rftdem_script_test(run:mapping_sof mapping_sof "fast;app" 600)
rftdem_script_test(run:field_file field_file "fast;app" 300)
rftdem_script_test(run:science_regression science_regression "fast;app" 900)

# Fault injection: the k-th write, fsync, rename or close of the results file fails (once, or
# from k on as on a full disk) for a sample of k of each kind; nothing committed is lost or
# corrupted, nothing crashes or hangs, and a rerun finishes the study.
add_library(rftdem_fault_inject MODULE fault_inject.c)
target_link_libraries(rftdem_fault_inject PRIVATE ${CMAKE_DL_LIBS})
add_test(NAME run:faults COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/faults.py
         $<TARGET_FILE:rftdem> ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/faults
         $<TARGET_FILE:rftdem_fault_inject>)
set_tests_properties(run:faults PROPERTIES LABELS "fast;app" TIMEOUT 900)
# Damaged results files (flipped bytes, crafted row counts): refused with a message or read,
# never a crash or a hang, by `report` and by a resuming `run`.
add_test(NAME run:damaged_files COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/damaged_files.py
         $<TARGET_FILE:rftdem> ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/damaged_files)
set_tests_properties(run:damaged_files PROPERTIES LABELS "fast;app" TIMEOUT 900)
