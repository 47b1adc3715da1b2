add_executable(bench_field bench_field.cpp)
target_link_libraries(bench_field PRIVATE field)
