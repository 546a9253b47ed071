# The fuzz targets as a library (the regression test replays their inputs in every build),
# and, with HMT_FUZZ (clang), one libFuzzer executable per target: fuzz_<target>.
add_library(hmt_fuzz_targets STATIC targets.cpp)
target_link_libraries(hmt_fuzz_targets PUBLIC hmt_io hmt_fitting hmt_design hmt_core PRIVATE hmt_options)
target_include_directories(hmt_fuzz_targets PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(hmt_fuzz_targets PRIVATE HMT_FUZZ_DIR="${PROJECT_SOURCE_DIR}/problems")
hmt_fuzz_instrument(hmt_fuzz_targets)

if(HMT_FUZZ)
  foreach(t steady_problem design_problem efficiency_map duty_csv catalogue cycle_problem trace_csv power_range topology_problem engine_csv)
    add_executable(fuzz_${t} fuzz_main.cpp)
    target_compile_definitions(fuzz_${t} PRIVATE HMT_FUZZ_TARGET=${t})
    target_link_libraries(fuzz_${t} PRIVATE hmt_fuzz_targets hmt_options)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()
