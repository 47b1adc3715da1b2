# dem/: bonded-particle DEM. Knows nothing of random fields or statistics.
add_library(dem
  packing.cpp
  specimen.cpp
  scene.cpp
  crush.cpp
  vtk.cpp
)
target_include_directories(dem PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dem PUBLIC Threads::Threads)
