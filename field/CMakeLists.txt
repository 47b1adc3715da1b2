# field/: random fields on point sets. Knows nothing of DEM.
# Anasazi/Trilinos headers are confined to one translation unit (kl_anasazi.cpp).
add_library(field
  random.cpp
  points.cpp
  cell_grid.cpp
  kernel.cpp
  kernel_registry.cpp
  gaussian.cpp
  exponential.cpp
  triangular.cpp
  triangular_separable.cpp
  lognormal.cpp
  sampler.cpp
  cholesky.cpp
  kl_anasazi.cpp
  kl_tensor.cpp
  vecchia.cpp
)
target_include_directories(field PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(field SYSTEM PRIVATE ${Trilinos_INCLUDE_DIRS} ${Trilinos_TPL_INCLUDE_DIRS})
target_link_libraries(field PUBLIC Eigen3::Eigen PRIVATE ${Trilinos_LIBRARIES} MPI::MPI_CXX)
