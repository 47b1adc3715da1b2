# DEM benchmark: ball-steps per CPU-second, steps to failure, time step, memory, phase times.
add_executable(bench_dem bench_dem.cpp)
target_link_libraries(bench_dem PRIVATE dem)
