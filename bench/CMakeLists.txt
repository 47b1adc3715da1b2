# Benchmarks: not tests. Each prints a table; run them on a Release build.
