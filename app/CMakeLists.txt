configure_file(version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/rftdem_version.hpp @ONLY)
# The git revision is read at every build (cmake/git_revision.cmake), not at configure time.
add_custom_target(rftdem_git_revision
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/generated/rftdem_git_revision.hpp
          -P ${PROJECT_SOURCE_DIR}/cmake/git_revision.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/generated/rftdem_git_revision.hpp
  COMMENT "git revision")
add_executable(rftdem main.cpp commands.cpp)
add_dependencies(rftdem rftdem_git_revision)
target_include_directories(rftdem PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(rftdem PRIVATE calibration uq CLI11::CLI11 fmt::fmt)
