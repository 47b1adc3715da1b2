# calibration/: NLopt around uq.
add_library(calibration
  placeholder.cpp
)
target_include_directories(calibration PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(calibration PUBLIC uq PRIVATE NLopt::nlopt)
