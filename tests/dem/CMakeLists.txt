# tests for dem/
rftdem_catch_test(test_dem LABELS "fast;dem"
  SOURCES test_linear_contact.cpp test_parallel_bond.cpp test_contact_bond.cpp test_bond_kernel.cpp test_cantilever.cpp test_energy.cpp
          test_stability.cpp test_crush.cpp test_packing.cpp test_specimen.cpp test_vtk.cpp test_integrator.cpp
  LINK dem)
rftdem_catch_test(test_dem_slow LABELS "slow;dem"
  SOURCES test_quasi_static.cpp test_similarity.cpp
  LINK dem)

# The kernels' ivdep loops are vector loops (Release with -march=native, where speed is meant):
# a loop left scalar keeps every result and loses a third of the speed, unseen by other tests.
if(CMAKE_BUILD_TYPE STREQUAL "Release" AND RFTDEM_NATIVE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_test(NAME dem:vectorised
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/vectorised.py ${PROJECT_BINARY_DIR}
                   ${PROJECT_SOURCE_DIR}/dem/parallel_bond.cpp ${PROJECT_SOURCE_DIR}/dem/linear_contact.cpp)
  set_tests_properties(dem:vectorised PROPERTIES LABELS "fast;dem" TIMEOUT 300)
endif()
