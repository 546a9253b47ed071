# hmt_design: design space, duty evaluator and the NLopt/Ipopt solvers.
add_library(hmt_design src/design_space.cpp src/jet.cpp src/evaluator.cpp src/cycle_evaluator.cpp src/optimise.cpp
            src/layout_design.cpp src/sampling.cpp)
target_include_directories(hmt_design PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(hmt_design PUBLIC hmt_core PRIVATE Ceres::ceres NLopt::nlopt PkgConfig::IPOPT fmt::fmt $<BUILD_INTERFACE:hmt_options>)
hmt_precompile(hmt_design <vector> <string> <Eigen/Core> <ceres/jet.h> <fmt/format.h>)
