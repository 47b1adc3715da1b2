namespace rftdem::calibration { int placeholder() { return 0; } }
