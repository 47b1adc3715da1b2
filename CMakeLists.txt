cmake_minimum_required(VERSION 3.22)
project(rftdem VERSION 0.1.0 LANGUAGES C CXX)

# Release by default: the DEM step loop is the product.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(RFTDEM_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
option(RFTDEM_NATIVE "Optimise for the build machine (-march=native)" ON)

add_compile_options(-Wall -Wextra)
# GCC 12 reports "may be used uninitialized" inside its own AVX-512 intrinsic headers
# whenever Eigen's packet code is inlined with -march=native (thousands of lines per
# build, none about this project); the warning is silenced so real ones stand out.
add_compile_options(-Wno-maybe-uninitialized)
if(RFTDEM_NATIVE)
  add_compile_options($<$<CONFIG:Release>:-march=native>)
endif()
if(RFTDEM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---- dependencies: all from Debian 12's packages (scripts/setup.sh) ----
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(MPI REQUIRED COMPONENTS C CXX)
# Trilinos links the OpenMPI build of HDF5; use the same one so only one HDF5 is loaded.
if(NOT HDF5_C_COMPILER_EXECUTABLE AND EXISTS /usr/bin/h5pcc.openmpi)
  set(HDF5_C_COMPILER_EXECUTABLE /usr/bin/h5pcc.openmpi)
endif()
if(NOT HDF5_CXX_COMPILER_EXECUTABLE AND EXISTS /usr/bin/h5c++.openmpi)
  set(HDF5_CXX_COMPILER_EXECUTABLE /usr/bin/h5c++.openmpi)
endif()
set(HDF5_PREFER_PARALLEL TRUE)
find_package(HDF5 REQUIRED COMPONENTS C CXX)
find_package(Trilinos 13.2 REQUIRED COMPONENTS Anasazi Epetra Teuchos)
find_package(NLopt REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(ZLIB REQUIRED)  # the compressed ParaView output
find_package(Catch2 REQUIRED)

include_directories(${CMAKE_CURRENT_SOURCE_DIR})

add_subdirectory(dem)
add_subdirectory(field)
add_subdirectory(uq)
add_subdirectory(calibration)
add_subdirectory(app)

include(CTest)
if(BUILD_TESTING)
  include(Catch)
  add_subdirectory(tests)
endif()
add_subdirectory(bench)

# The Python interface (python/): built when Debian's pybind11-dev is installed, skipped
# otherwise so the C++ build never depends on it. Debian's interpreter is the one it targets.
if(NOT PYTHON_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(PYTHON_EXECUTABLE /usr/bin/python3)
endif()
find_package(pybind11 CONFIG QUIET)
if(pybind11_FOUND)
  add_subdirectory(python)
else()
  message(STATUS "pybind11 not found (Debian: pybind11-dev): the Python module is not built")
endif()
