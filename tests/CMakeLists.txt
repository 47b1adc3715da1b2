# One Catch2 executable per module; CTest labels split the fast set from the slow and MPI sets.
# rftdem_catch_test(<target> LABELS <labels...> SOURCES <files...> LINK <libs...>)
function(rftdem_catch_test target)
  cmake_parse_arguments(T "" "" "LABELS;SOURCES;LINK" ${ARGN})
  add_executable(${target} ${T_SOURCES})
  target_link_libraries(${target} PRIVATE ${T_LINK} Catch2::Catch2WithMain)
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
  # Catch's discovery script splits a label list into separate properties, so only the
  # first label (the speed class: fast, slow or mpi) is attached; the module is in the
  # test-name prefix (ctest -R '^test_dem').
  list(GET T_LABELS 0 labels)
  catch_discover_tests(${target}
    TEST_PREFIX "${target}:"
    PROPERTIES LABELS "${labels}"
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endfunction()

add_subdirectory(dem)
add_subdirectory(field)
add_subdirectory(uq)
add_subdirectory(app)
add_subdirectory(calibration)
