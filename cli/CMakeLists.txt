# The `hmt` command line.
add_executable(hmt main.cpp interrupt.cpp ranks.cpp steady_command.cpp fit_command.cpp size_laws_command.cpp optimise_command.cpp simulate_command.cpp study_command.cpp ranges_command.cpp sweep_command.cpp)
target_link_libraries(hmt PRIVATE hmt_io hmt_fitting hmt_design hmt_core nlohmann_json::nlohmann_json CLI11::CLI11 fmt::fmt hmt_options)
target_compile_definitions(hmt PRIVATE HMT_VERSION="${PROJECT_VERSION}")
hmt_precompile(hmt <vector> <string> <Eigen/Core> <nlohmann/json.hpp> <fmt/format.h> <CLI/CLI.hpp>)
if(HMT_MPI)
  target_compile_definitions(hmt PRIVATE HMT_WITH_MPI)
  target_link_libraries(hmt PRIVATE MPI::MPI_CXX)
endif()
# The commands share most of their template instantiations (JSON, fmt, CLI11, the readers):
# compiled as two unity batches they build in about half the CPU time of eleven TUs.
set_target_properties(hmt PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 6)
