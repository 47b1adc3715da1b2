namespace rftdem::uq { int placeholder() { return 0; } }
