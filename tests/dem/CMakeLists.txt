# tests for dem/
rftdem_catch_test(test_dem LABELS "fast;dem"
  SOURCES test_linear_contact.cpp test_parallel_bond.cpp test_cantilever.cpp test_energy.cpp
          test_stability.cpp test_crush.cpp
  LINK dem)
