# dem/: bonded-particle DEM. Knows nothing of random fields or statistics.
# Every source of the folder: a new kernel, method or law is its file plus one registration line.
file(GLOB DEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(dem ${DEM_SOURCES})
target_include_directories(dem PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dem PUBLIC Threads::Threads PRIVATE fmt::fmt ZLIB::ZLIB)
# sqrt without errno lets the bond and contact kernels vectorise. IEEE semantics are
# kept (no fast-math): NaN detection and bit-reproducibility depend on it.
# -fopenmp-simd: only the `omp simd` reductions of the integrator (no OpenMP runtime).
target_compile_options(dem PRIVATE -fno-math-errno -fopenmp-simd)
# The bond and pair kernels' loops hold conditional products (the Coulomb cap, a pair that
# does not touch): without masked vector division (AVX2 and older), GCC keeps such a loop
# scalar unless it may assume that no floating-point operation traps. The values are IEEE's
# either way; only the traps, which rftdem never enables, are given up.
set_source_files_properties(linear_contact.cpp PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
# The bond kernel is most of a crush's time; unrolling its passes saves 1 % of a 1.18 mm run
# (farm-bench, 5 pairs, 0.980-0.992) and changes no result.
set_source_files_properties(parallel_bond.cpp
  PROPERTIES COMPILE_OPTIONS "-fno-trapping-math;-funroll-loops")
