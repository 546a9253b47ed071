cmake_minimum_required(VERSION 3.20)
project(hmtkit VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HMT_NATIVE "Optimise for this machine's instruction set (-march=native)" ON)
option(HMT_BUILD_TESTS "Build the Catch2 test suite" ON)
option(HMT_BUILD_BENCHMARKS "Build the benchmark executables" ON)
option(HMT_THREADED_TESTS "Also build hmt_threaded_tests (the threaded tests alone, for ThreadSanitizer)" OFF)

include(cmake/HmtDependencies.cmake)
include(cmake/HmtWarnings.cmake)

# Where the public data lives (read, never copied): ../shared/data beside the checkout.
set(HMT_SHARED_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder with the third-party efficiency maps (tests skip when absent)")

add_subdirectory(core)
add_subdirectory(fitting)
add_subdirectory(design)
add_subdirectory(io)
add_subdirectory(cli)

if(HMT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HMT_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
