# hmt_io: problem files (TOML) and outputs (CSV, JSON, reports, gnuplot).
add_library(hmt_io
  src/toml_reader.cpp
  src/study.cpp
  src/topology_problem.cpp
  src/problem.cpp
  src/steady_run.cpp
  src/topology_steady.cpp
  src/design_problem.cpp
  src/gnuplot.cpp
  src/csv_rows.cpp
  src/engine_maps.cpp
  src/cycle_problem.cpp
  src/cycle_run.cpp)
target_include_directories(hmt_io PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(hmt_io
  PUBLIC hmt_core hmt_design nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus
  PRIVATE fmt::fmt $<BUILD_INTERFACE:hmt_options>)
hmt_fuzz_instrument(hmt_io)
hmt_precompile(hmt_io <vector> <string> <Eigen/Core> <nlohmann/json.hpp> <fmt/format.h> <toml++/toml.h>)
