namespace rftdem::field { int placeholder() { return 0; } }
