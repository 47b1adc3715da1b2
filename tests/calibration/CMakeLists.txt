rftdem_catch_test(test_calibration LABELS "fast;calibration" SOURCES test_calibrate.cpp LINK calibration)
