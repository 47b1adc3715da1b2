# tests for uq/
rftdem_catch_test(test_uq LABELS "fast;uq"
  SOURCES
    test_weibull.cpp
    test_size_effect.cpp
    test_results_store.cpp
    test_summary.cpp
    test_mapping.cpp
    test_control_variate.cpp
    test_multi_fidelity.cpp
    test_run_control.cpp
  LINK uq)

# python/scripts/plot_results.py on a synthetic study written by the hidden "[.synthetic]" case of
# test_uq (real store, real estimators). Debian's python3 (scripts/setup.sh installs
# python3-matplotlib, python3-h5py, python3-numpy), not whatever python3 comes first on PATH.
find_program(RFTDEM_SYSTEM_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(RFTDEM_SYSTEM_PYTHON3)
  set(synthetic_results ${CMAKE_CURRENT_BINARY_DIR}/synthetic_results.h5)
  add_test(NAME uq:synthetic_results COMMAND test_uq "[.synthetic]")
  set_tests_properties(uq:synthetic_results PROPERTIES
    LABELS "slow;uq;plot" FIXTURES_SETUP synthetic_results
    ENVIRONMENT "RFTDEM_SYNTHETIC_RESULTS=${synthetic_results}")
  add_test(NAME uq:plot_results
    COMMAND ${RFTDEM_SYSTEM_PYTHON3} ${PROJECT_SOURCE_DIR}/python/scripts/plot_results.py
            ${synthetic_results} --out ${CMAKE_CURRENT_BINARY_DIR}/synthetic_plots --check-layout)
  set_tests_properties(uq:plot_results PROPERTIES
    LABELS "slow;uq;plot" FIXTURES_REQUIRED synthetic_results
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python"
    PASS_REGULAR_EXPRESSION "wrote .*size_effect.png.*wrote .*trend_field.cov.png")
endif()

# A declared section (the mechanism calibration/ uses for [calibration]); its own process.
rftdem_catch_test(test_sections LABELS "fast;uq" SOURCES test_sections.cpp LINK uq)

# The shared counter that hands crushes to whichever MPI rank is free: 3 ranks on any machine.
add_executable(mpi_counter mpi_counter.cpp)
target_link_libraries(mpi_counter PRIVATE uq)
add_test(NAME uq:mpi_counter
  COMMAND ${MPIEXEC_EXECUTABLE} --oversubscribe ${MPIEXEC_NUMPROC_FLAG} 3 $<TARGET_FILE:mpi_counter>)
set_tests_properties(uq:mpi_counter PROPERTIES LABELS "fast;uq;mpi" TIMEOUT 120
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
