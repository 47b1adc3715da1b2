# One Catch2 executable per module; CTest labels split the fast set from the slow and MPI sets.
# rftdem_catch_test(<target> LABELS <labels...> SOURCES <files...> LINK <libs...>)
function(rftdem_catch_test target)
  cmake_parse_arguments(T "" "" "LABELS;SOURCES;LINK" ${ARGN})
  add_executable(${target} ${T_SOURCES})
  target_link_libraries(${target} PRIVATE ${T_LINK} Catch2::Catch2WithMain)
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
  catch_discover_tests(${target}
    TEST_PREFIX "${target}:"
    TEST_LIST ${target}_TESTS
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  # Catch's discovery script splits a PROPERTIES list into separate properties, so the
  # labels are attached by a second include file that CTest reads after the discovered
  # tests: it walks the list of test names the discovery script sets.
  set(labels_file ${CMAKE_CURRENT_BINARY_DIR}/${target}_labels.cmake)
  file(WRITE ${labels_file}
    "foreach(t IN LISTS ${target}_TESTS)\n"
    "  set_tests_properties(\"\${t}\" PROPERTIES LABELS \"${T_LABELS}\")\n"
    "endforeach()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${labels_file})
endfunction()

add_subdirectory(dem)
add_subdirectory(field)
add_subdirectory(uq)
add_subdirectory(app)
add_subdirectory(calibration)
