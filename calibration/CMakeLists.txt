# calibration/: NLopt around uq (docs/model.md 7.1).
add_library(calibration
  calibrate.cpp
  calibrated_study.cpp
  monte_carlo.cpp
)
target_include_directories(calibration PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(calibration PUBLIC uq PRIVATE NLopt::nlopt fmt::fmt)
