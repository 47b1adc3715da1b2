# The stability matrix: stiff and extreme inputs, each with the outcome it must have.
add_executable(stability_matrix stability_matrix.cpp)
target_link_libraries(stability_matrix PRIVATE calibration uq fmt::fmt)
target_compile_definitions(stability_matrix PRIVATE RFTDEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
