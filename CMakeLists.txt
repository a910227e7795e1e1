# SPDX-License-Identifier: AGPL-3.0-or-later
cmake_minimum_required(VERSION 3.18)
project(seistet VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# AddressSanitizer + UndefinedBehaviorSanitizer over every target (scripts/test-sanitized.sh).
# Undefined behaviour stops the program, so that a test cannot pass over it.
option(SEISTET_SANITIZE "Build with -fsanitize=address,undefined" OFF)
if(SEISTET_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g1)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(MPI REQUIRED COMPONENTS C CXX)
find_package(CGAL 5.5 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
set(HDF5_PREFER_PARALLEL TRUE)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)

# TetGen 1.5 (Debian libtet1.5-dev) ships no CMake config: wrap it in an imported target.
find_path(TETGEN_INCLUDE_DIR tetgen.h REQUIRED)
find_library(TETGEN_LIBRARY tet REQUIRED)
add_library(TetGen::TetGen UNKNOWN IMPORTED)
set_target_properties(TetGen::TetGen PROPERTIES
  IMPORTED_LOCATION "${TETGEN_LIBRARY}"
  INTERFACE_INCLUDE_DIRECTORIES "${TETGEN_INCLUDE_DIR}"
  INTERFACE_COMPILE_DEFINITIONS TETLIBRARY)

# segyio (Debian libsegyio-dev): its CMake config names no location for Release builds.
find_path(SEGYIO_INCLUDE_DIR segyio/segy.h REQUIRED)
find_library(SEGYIO_LIBRARY segyio REQUIRED)
add_library(segyio::segyio UNKNOWN IMPORTED)
set_target_properties(segyio::segyio PROPERTIES
  IMPORTED_LOCATION "${SEGYIO_LIBRARY}"
  INTERFACE_INCLUDE_DIRECTORIES "${SEGYIO_INCLUDE_DIR}")

function(seistet_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-parameter)
endfunction()

add_subdirectory(src/core)
add_subdirectory(src/io)
add_subdirectory(src/quality)
add_subdirectory(models)
add_subdirectory(interfaces)
add_subdirectory(subdomain)
add_subdirectory(merge)
add_subdirectory(mpi)
add_subdirectory(src/pipeline)
add_subdirectory(src/cli)

option(SEISTET_BUILD_TESTS "Build the GoogleTest suites" ON)
if(SEISTET_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
