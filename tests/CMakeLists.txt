find_package(Catch2 2 REQUIRED)
include(Catch)

add_executable(hmt_tests
  main.cpp
  test_num.cpp
  test_loss_models.cpp
  test_planetary.cpp
  test_steady_state.cpp
  test_batch.cpp
  test_jet.cpp
  test_problem_file.cpp
  test_cli.cpp
  test_dependencies.cpp
  test_readme_example.cpp
  test_fitting.cpp
  test_size_scaling.cpp
  test_design.cpp
  test_hardening.cpp
  test_fuzz_regressions.cpp
  test_dynamics.cpp
  test_cycle_batch.cpp
  test_reference.cpp
  test_cycle_design.cpp
  test_thesis_scenarios.cpp
  test_topology.cpp
  test_range_circuit.cpp
  test_layout_design.cpp
  test_sampling.cpp
  test_fuel_map.cpp
  test_quasi_static.cpp)
add_subdirectory(fuzz)
target_link_libraries(hmt_tests PRIVATE hmt_fuzz_targets hmt_reference hmt_core hmt_io hmt_fitting hmt_design Catch2::Catch2 Ceres::ceres NLopt::nlopt PkgConfig::IPOPT hmt_options)
target_compile_definitions(hmt_tests PRIVATE
  HMT_BINARY="$<TARGET_FILE:hmt>"
  HMT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  HMT_SHARED_DATA_DIR="${HMT_SHARED_DATA_DIR}"
  HMT_FUZZ_INPUTS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fuzz")
if(HMT_SANITIZE)
  target_compile_definitions(hmt_tests PRIVATE HMT_SANITIZED=1)
endif()
add_dependencies(hmt_tests hmt)
# The test sources at -O1 (CI time): the libraries and the `hmt` binary they test stay at the
# build's level; what the tests instantiate themselves (Jets, lanes cases) is checked at -O1 here
# and in the sanitizer builds alike.
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  target_compile_options(hmt_tests PRIVATE -O1)
endif()
hmt_precompile(hmt_tests <vector> <string> <Eigen/Core> <ceres/jet.h> <nlohmann/json.hpp> <catch2/catch.hpp>)
# main.cpp defines CATCH_CONFIG_MAIN before it includes Catch. It is Catch's runner, not code
# under test: at -O0 it compiles in a third of the time (CI time; it stays instrumented in the
# sanitizer builds, so the inline functions it shares with the tests are checked either way).
set_source_files_properties(main.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON SKIP_UNITY_BUILD_INCLUSION ON
                            COMPILE_OPTIONS "-O0;-g0")
# CI time: the test sources compile in unity batches (they share Catch's and the models'
# instantiations). Alone: test_cli.cpp, whose hmt() helper would meet namespace hmt, and the
# two that include <ceres/ceres.h>, whose glog CHECK would replace Catch's in the files after.
set_source_files_properties(test_cli.cpp test_dependencies.cpp test_fitting.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
set_target_properties(hmt_tests PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 6)
catch_discover_tests(hmt_tests)
# After the discovered tests: their costs, for the order CTest starts them in.
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_SOURCE_DIR}/ctest_costs.cmake)

# The threaded tests alone (batch evaluation, thread pool, cancellation): what
# scripts/tsan.sh builds and runs under ThreadSanitizer without the rest of the suite.
if(HMT_THREADED_TESTS)
  add_executable(hmt_threaded_tests main.cpp test_batch.cpp test_hardening.cpp test_cycle_batch.cpp)
  target_link_libraries(hmt_threaded_tests PRIVATE hmt_core Catch2::Catch2 hmt_options)
endif()
