# field/: random fields on point sets. Knows nothing of DEM.
# Anasazi/Trilinos headers are confined to one translation unit (kl_anasazi.cpp).
# Every source of the folder: a new kernel, method or law is its file plus one registration line.
file(GLOB FIELD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(field ${FIELD_SOURCES})
target_include_directories(field PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(field SYSTEM PRIVATE ${Trilinos_INCLUDE_DIRS} ${Trilinos_TPL_INCLUDE_DIRS})
target_link_libraries(field PUBLIC Eigen3::Eigen PRIVATE ${Trilinos_LIBRARIES} MPI::MPI_CXX)
