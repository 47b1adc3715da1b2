configure_file(version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/rftdem_version.hpp @ONLY)
add_executable(rftdem main.cpp commands.cpp)
target_include_directories(rftdem PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(rftdem PRIVATE calibration uq CLI11::CLI11 fmt::fmt)
