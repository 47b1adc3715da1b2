# The control variate against plain Monte Carlo on a large reference.
add_executable(cv_validation cv_validation.cpp)
target_link_libraries(cv_validation PRIVATE uq calibration fmt::fmt)
# The results store's append cost at 10^4 records.
add_executable(store_append store_append.cpp)
target_link_libraries(store_append PRIVATE uq fmt::fmt)
