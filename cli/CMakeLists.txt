# The `hmt` command line.
add_executable(hmt main.cpp interrupt.cpp ranks.cpp steady_command.cpp fit_command.cpp size_laws_command.cpp optimise_command.cpp simulate_command.cpp study_command.cpp ranges_command.cpp sweep_command.cpp)
target_link_libraries(hmt PRIVATE hmt_io hmt_fitting hmt_design hmt_core nlohmann_json::nlohmann_json CLI11::CLI11 fmt::fmt hmt_options)
target_compile_definitions(hmt PRIVATE HMT_VERSION="${PROJECT_VERSION}")
hmt_precompile(hmt <vector> <string> <Eigen/Core> <nlohmann/json.hpp> <fmt/format.h> <CLI/CLI.hpp>)
if(HMT_MPI)
  target_compile_definitions(hmt PRIVATE HMT_WITH_MPI)
  target_link_libraries(hmt PRIVATE MPI::MPI_CXX)
endif()
