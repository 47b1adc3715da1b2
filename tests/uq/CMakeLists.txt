# tests for uq/
rftdem_catch_test(test_uq LABELS "fast;uq"
  SOURCES
    test_weibull.cpp
    test_size_effect.cpp
    test_results_store.cpp
  LINK uq)
