# calibration/: NLopt around uq (docs/model.md 7.1); owns the [calibration] section.
add_library(calibration
  calibrate.cpp
  calibrated_study.cpp
  monte_carlo.cpp
  section.cpp
)
target_include_directories(calibration PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(calibration PUBLIC uq PRIVATE NLopt::nlopt fmt::fmt)
