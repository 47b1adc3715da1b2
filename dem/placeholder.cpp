namespace rftdem::dem { int placeholder() { return 0; } }
