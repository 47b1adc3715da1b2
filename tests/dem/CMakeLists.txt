# tests for dem/
rftdem_catch_test(test_dem LABELS "fast;dem"
  SOURCES test_linear_contact.cpp test_parallel_bond.cpp test_contact_bond.cpp test_bond_kernel.cpp test_cantilever.cpp test_energy.cpp
          test_stability.cpp test_crush.cpp test_packing.cpp test_specimen.cpp test_vtk.cpp test_integrator.cpp
  LINK dem)
rftdem_catch_test(test_dem_slow LABELS "slow;dem"
  SOURCES test_quasi_static.cpp test_similarity.cpp
  LINK dem)
