# tests for field/
rftdem_catch_test(test_field LABELS "fast;field"
  SOURCES test_random.cpp test_kernels.cpp test_lognormal.cpp test_cholesky.cpp test_kl.cpp
  LINK field)
