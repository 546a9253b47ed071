# An application that uses an installed hmtkit, outside hmtkit's own tree:
#   cmake -S examples/consumer -B build-consumer -DCMAKE_PREFIX_PATH=/where/hmtkit/is/installed
#   cmake --build build-consumer && build-consumer/steady_check problems/thesis_output_coupled.toml
# scripts/check-install.sh does exactly this in CI.
cmake_minimum_required(VERSION 3.20)
project(hmtkit_consumer LANGUAGES CXX)

find_package(hmtkit 0.1 REQUIRED)

# The steady-state core alone: a transmission built in code.
add_executable(core_only core_only.cpp)
target_link_libraries(core_only PRIVATE hmtkit::core)

# A shipped problem file, read and solved through the io layer.
add_executable(steady_check steady_check.cpp)
target_link_libraries(steady_check PRIVATE hmtkit::io)
