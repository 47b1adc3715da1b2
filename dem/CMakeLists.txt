# dem/: bonded-particle DEM. Knows nothing of random fields or statistics.
add_library(dem
  placeholder.cpp
)
target_include_directories(dem PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dem PUBLIC Threads::Threads)
