cmake_minimum_required(VERSION 3.20)
project(hmtkit VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HMT_NATIVE "Build for this machine's instruction set (-march=native); the default is portable" OFF)
if(HMT_NATIVE)
  set(HMT_NATIVE_01 1)
else()
  set(HMT_NATIVE_01 0)
endif()
option(HMT_BUILD_TESTS "Build the Catch2 test suite" ON)
option(HMT_BUILD_BENCHMARKS "Build the benchmark executables" ON)
option(HMT_PYTHON "Build the Python module (python/, pybind11)" OFF)
option(HMT_THREADED_TESTS "Also build hmt_threaded_tests (the threaded tests alone, for ThreadSanitizer)" OFF)

# Static libraries that a Python module (python/) can link into a shared object.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

include(cmake/HmtDependencies.cmake)
include(cmake/HmtWarnings.cmake)
include(cmake/HmtKernels.cmake)

# Where the public data lives (read, never copied): ../shared/data beside the checkout.
set(HMT_SHARED_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder with the third-party efficiency maps (tests skip when absent)")

# hmt/version.hpp: the version the headers belong to (installed beside them).
set(HMT_GENERATED_INCLUDE_DIR "${PROJECT_BINARY_DIR}/generated/include")
configure_file(cmake/version.hpp.in "${HMT_GENERATED_INCLUDE_DIR}/hmt/version.hpp" @ONLY)

if(HMT_BUILD_TESTS)
  enable_testing()  # before python/, which registers its tests too
endif()

add_subdirectory(core)
add_subdirectory(fitting)
add_subdirectory(design)
add_subdirectory(io)
add_subdirectory(cli)
if(HMT_PYTHON)
  # Debian's interpreter, whose numpy and pybind11 the packages install (not a pyenv one on PATH).
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  add_subdirectory(python)
endif()

include(cmake/HmtInstall.cmake)

if(HMT_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(HMT_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
