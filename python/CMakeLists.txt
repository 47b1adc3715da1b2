# python/: the `rftdem` Python package, a compiled module (_rftdem, pybind11) and the pure-Python
# helpers around it. Both land in <build>/python/rftdem, so that
#   PYTHONPATH=<build>/python /usr/bin/python3 -c "import rftdem"
# works from the build tree with nothing installed.

# A Python extension is a shared object, so the static libraries it links must be
# position-independent. They are the same objects the command links, which is what keeps
# Python's records bit-identical to the command line's.
set_target_properties(dem field uq calibration PROPERTIES POSITION_INDEPENDENT_CODE ON)

set(RFTDEM_PY_DIR ${CMAKE_BINARY_DIR}/python/rftdem)
pybind11_add_module(_rftdem MODULE NO_EXTRAS bindings.cpp)  # no LTO: the libraries are linked as built
target_link_libraries(_rftdem PRIVATE calibration uq)
add_dependencies(_rftdem rftdem_git_revision)
target_include_directories(_rftdem PRIVATE ${PROJECT_BINARY_DIR}/app/generated)
set_target_properties(_rftdem PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${RFTDEM_PY_DIR})

# The pure-Python part is copied beside the module (configure_file re-copies it on change).
file(GLOB rftdem_py_sources RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}/rftdem
     CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/rftdem/*.py)
foreach(f ${rftdem_py_sources})
  configure_file(rftdem/${f} ${RFTDEM_PY_DIR}/${f} COPYONLY)
endforeach()

# `cmake --install build` (prefix /usr/local): the package into the site folder Debian's python3
# reads for locally installed packages, /usr/local/lib/python3.X/dist-packages.
set(RFTDEM_PY_SITE lib/python${PYTHON_VERSION_MAJOR}.${PYTHON_VERSION_MINOR}/dist-packages/rftdem)
install(TARGETS _rftdem LIBRARY DESTINATION ${RFTDEM_PY_SITE})
install(DIRECTORY rftdem/ DESTINATION ${RFTDEM_PY_SITE} FILES_MATCHING PATTERN "*.py")

if(BUILD_TESTING)
  # pytest from Debian's python3-pytest, on the build tree's package. The CLI binary is the
  # reference the bit-identity test compares against; the studies are the tests' tiny ones.
  add_test(NAME python:pytest
           COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider
                   --basetemp=${CMAKE_CURRENT_BINARY_DIR}/pytest-work ${CMAKE_CURRENT_SOURCE_DIR}/tests
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(python:pytest PROPERTIES
    LABELS "fast;python"
    TIMEOUT 600
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;RFTDEM_BIN=$<TARGET_FILE:rftdem>;RFTDEM_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
  # The shipped Python examples at a small size.
  add_test(NAME python:example_custom_sweep
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/python/scripts/custom_sweep.py --small --fresh
                   --work ${CMAKE_CURRENT_BINARY_DIR}/work/custom_sweep)
  add_test(NAME python:example_openturns_sobol
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/python/scripts/openturns_sobol.py --small --fresh
                   --work ${CMAKE_CURRENT_BINARY_DIR}/work/openturns_sobol)
  set_tests_properties(python:example_custom_sweep python:example_openturns_sobol PROPERTIES
    LABELS "fast;python"
    TIMEOUT 600
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python")
endif()
