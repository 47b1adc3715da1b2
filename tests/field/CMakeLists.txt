# tests for field/
rftdem_catch_test(test_field LABELS "fast;field"
  SOURCES test_random.cpp test_kernels.cpp test_lognormal.cpp test_cholesky.cpp test_kl.cpp test_kl_tensor.cpp test_vecchia.cpp test_sampler.cpp
  LINK field)
rftdem_catch_test(test_field_slow LABELS "slow;field"
  SOURCES test_sampler_slow.cpp
  LINK field)
