# The control variate against plain Monte Carlo on a large reference.
add_executable(cv_validation cv_validation.cpp)
target_link_libraries(cv_validation PRIVATE uq fmt::fmt)
