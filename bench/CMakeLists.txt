# Benchmarks: not tests. Each prints a table; run them on a Release build.
add_subdirectory(dem)
add_subdirectory(field)
add_subdirectory(stability)
add_subdirectory(uq)
