# hmt_design: design space, duty evaluator and the NLopt/Ipopt solvers.
add_library(hmt_design src/design_space.cpp src/jet.cpp src/evaluator.cpp src/cycle_evaluator.cpp src/optimise.cpp
            src/layout_design.cpp src/layout_search.cpp src/process_share.cpp src/sampling.cpp)
target_include_directories(hmt_design PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(hmt_design PUBLIC hmt_core PRIVATE Ceres::ceres NLopt::nlopt PkgConfig::IPOPT fmt::fmt $<BUILD_INTERFACE:hmt_options>)
hmt_precompile(hmt_design <vector> <string> <Eigen/Core> <ceres/jet.h> <fmt/format.h>)
# The Jet arithmetic of the design gradients (ceres::Jet's Eigen expressions) inlined: GCC
# otherwise leaves Eigen's assignment loops as calls, one per Jet operation, in the kernels'
# large functions; forced, the gradient evaluations run 10-18 % faster and these two files
# compile faster (docs/benchmarks/optimise-epyc-2core-stop19.txt at 6b9e496). The macro differs from the
# precompiled header's, so these files go without it.
set_source_files_properties(src/jet.cpp src/evaluator.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON
  COMPILE_DEFINITIONS "EIGEN_STRONG_INLINE=__attribute__((always_inline)) inline")

# The kernel modules (hmt/kernel.hpp): the evaluators and the core for each instruction set,
# behind one exported table (kernel_module.cpp). Self-contained: -Bsymbolic and the version
# script bind every symbol inside the module and export only the table (its own copies of
# the inline and template code, compiled for its instruction set, never replace the
# library's), and --no-undefined proves it needs nothing but the C++ runtime and fmt: it
# does not link Ceres, whose Eigen types are built for 16 bytes (Jets are header code).
foreach(isa IN LISTS HMT_KERNEL_ISAS)
  add_library(hmt_design_${isa} STATIC src/design_space.cpp src/jet.cpp src/evaluator.cpp src/cycle_evaluator.cpp
              src/layout_design.cpp)
  hmt_kernel_variant(hmt_design_${isa} ${isa})
  target_include_directories(hmt_design_${isa} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                             PRIVATE $<TARGET_PROPERTY:Ceres::ceres,INTERFACE_INCLUDE_DIRECTORIES>)
  target_compile_definitions(hmt_design_${isa} PRIVATE $<TARGET_PROPERTY:Ceres::ceres,INTERFACE_COMPILE_DEFINITIONS>)
  target_link_libraries(hmt_design_${isa} PUBLIC hmt_core_${isa} PRIVATE hmt_options fmt::fmt)
  hmt_precompile(hmt_design_${isa} <vector> <string> <Eigen/Core> <ceres/jet.h> <fmt/format.h>)

  add_library(hmt_kernel_${isa} MODULE src/kernel_module.cpp)
  hmt_kernel_variant(hmt_kernel_${isa} ${isa})
  target_include_directories(hmt_kernel_${isa} PRIVATE $<TARGET_PROPERTY:Ceres::ceres,INTERFACE_INCLUDE_DIRECTORIES>)
  target_link_libraries(hmt_kernel_${isa} PRIVATE hmt_design_${isa} hmt_core_${isa} hmt_options fmt::fmt)
  target_link_options(hmt_kernel_${isa} PRIVATE -Wl,--no-undefined -Wl,-Bsymbolic
                      "-Wl,--version-script=${PROJECT_SOURCE_DIR}/cmake/kernel_module.map")
  set_target_properties(hmt_kernel_${isa} PROPERTIES EXCLUDE_FROM_ALL OFF LIBRARY_OUTPUT_DIRECTORY "${HMT_KERNEL_BUILD_DIR}"
                        LINK_DEPENDS "${PROJECT_SOURCE_DIR}/cmake/kernel_module.map")
  # Every binary that links the library is built with its modules.
  add_dependencies(hmt_core hmt_kernel_${isa})
endforeach()
