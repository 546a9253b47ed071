# hmt_design: design space, duty evaluator and the NLopt/Ipopt solvers.
add_library(hmt_design src/design_space.cpp src/jet.cpp src/evaluator.cpp src/cycle_evaluator.cpp src/optimise.cpp
            src/layout_design.cpp src/sampling.cpp)
target_include_directories(hmt_design PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(hmt_design PUBLIC hmt_core PRIVATE Ceres::ceres NLopt::nlopt PkgConfig::IPOPT fmt::fmt $<BUILD_INTERFACE:hmt_options>)
hmt_precompile(hmt_design <vector> <string> <Eigen/Core> <ceres/jet.h> <fmt/format.h>)
# The Jet arithmetic of the design gradients (ceres::Jet's Eigen expressions) inlined: GCC
# otherwise leaves Eigen's assignment loops as calls, one per Jet operation, in the kernels'
# large functions; forced, the gradient evaluations run 10-18 % faster and these two files
# compile faster (docs/benchmarks/optimise-epyc-2core-stop19.txt). The macro differs from the
# precompiled header's, so these files go without it.
set_source_files_properties(src/jet.cpp src/evaluator.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON
  COMPILE_DEFINITIONS "EIGEN_STRONG_INLINE=__attribute__((always_inline)) inline")
