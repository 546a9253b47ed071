# hmt_core: the steady-state physics. Depends on Eigen only.
set(HMT_CORE_SOURCES
  src/planetary.cpp
  src/circuit.cpp
  src/steady_state.cpp
  src/steady_state_lanes.cpp
  src/batch.cpp
  src/options.cpp
  src/input_file.cpp
  src/piecewise_linear.cpp
  src/operating_line.cpp
  src/quasi_static.cpp
  src/dynamics.cpp
  src/simulation.cpp
  src/cycle_batch.cpp
  src/topology.cpp
  src/range_circuit.cpp
  src/kernel_abi.cpp)
list(TRANSFORM HMT_CORE_SOURCES PREPEND "${CMAKE_CURRENT_SOURCE_DIR}/")
add_library(hmt_core ${HMT_CORE_SOURCES} src/kernel.cpp)
target_include_directories(hmt_core PRIVATE "${HMT_PRIVATE_INCLUDE_DIR}")
target_include_directories(hmt_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                           $<BUILD_INTERFACE:${HMT_GENERATED_INCLUDE_DIR}>)
target_link_libraries(hmt_core PUBLIC Eigen3::Eigen Threads::Threads ${CMAKE_DL_LIBS} PRIVATE $<BUILD_INTERFACE:hmt_options> fmt::fmt)
target_compile_features(hmt_core PUBLIC cxx_std_20)
# sqrt on lanes vectorises only when it need not set errno.
target_compile_options(hmt_core PUBLIC -fno-math-errno)
if(HMT_NATIVE)
  # Public, and so in the installed package too: callers inline the templated kernels and pass
  # lanes by value, so they must agree on the instruction set. A native package is for
  # machines like this one; the default build is portable (docs/library.md).
  target_compile_options(hmt_core PUBLIC -march=native)
endif()

# hmt_reference: the CVODE reference integrator of the dynamic model (tests, benchmarks).
add_library(hmt_reference src/cvode_reference.cpp)
target_link_libraries(hmt_reference PUBLIC hmt_core PRIVATE hmt_sundials hmt_options)

# The core of each kernel module (cmake/HmtKernels.cmake; linked into the module in design/).
foreach(isa IN LISTS HMT_KERNEL_ISAS)
  add_library(hmt_core_${isa} STATIC ${HMT_CORE_SOURCES})
  hmt_kernel_variant(hmt_core_${isa} ${isa})
  target_include_directories(hmt_core_${isa} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include ${HMT_GENERATED_INCLUDE_DIR})
  target_link_libraries(hmt_core_${isa} PUBLIC Eigen3::Eigen Threads::Threads PRIVATE hmt_options fmt::fmt)
endforeach()
