# The kernel modules (hmt/kernel.hpp): the hot code compiled once more for each instruction
# set above the SSE2 baseline, into libhmt_kernel_<isa>.so, loaded at run time by the library.
# A native build (-march=native) has none: its one kernel is this machine's.
if(HMT_NATIVE OR HMT_SANITIZE)
  # A native build's one kernel is this machine's; a sanitizer build checks the one source
  # once (and Eigen allocates differently under ASan, see below).
  set(_hmt_isas "")
else()
  set(_hmt_isas "avx2;avx512")
endif()
set(HMT_KERNEL_ISAS "${_hmt_isas}" CACHE STRING
    "Kernel modules to build beside the SSE2 baseline (avx2, avx512; empty for none)")
foreach(isa IN LISTS HMT_KERNEL_ISAS)
  if(NOT isa MATCHES "^(avx2|avx512)$")
    message(FATAL_ERROR "HMT_KERNEL_ISAS: unknown instruction set '${isa}' (avx2, avx512)")
  endif()
endforeach()
# x86-64-v3: AVX2, FMA, BMI2 (Haswell, Zen); v4: AVX-512 F/BW/CD/DQ/VL (Skylake-X, Zen 4).
set(HMT_ISA_FLAGS_avx2 -march=x86-64-v3 -mtune=generic)
set(HMT_ISA_FLAGS_avx512 -march=x86-64-v4 -mtune=generic)

include(GNUInstallDirs)
set(HMT_KERNEL_BUILD_DIR "${PROJECT_BINARY_DIR}/kernels")
set(HMT_KERNEL_INSTALL_DIR "${CMAKE_INSTALL_FULL_LIBDIR}/hmtkit")
# A token drawn once per build tree: a module is used only by the library built with it.
if(NOT HMT_BUILD_TOKEN)
  string(RANDOM LENGTH 16 _hmt_token)
  string(TIMESTAMP _hmt_time "%Y%m%dT%H%M%S" UTC)
  set(HMT_BUILD_TOKEN "${_hmt_time}-${_hmt_token}" CACHE INTERNAL "ties kernel modules to their library")
endif()
set(HMT_PRIVATE_INCLUDE_DIR "${PROJECT_BINARY_DIR}/generated/private")
configure_file(${CMAKE_CURRENT_LIST_DIR}/kernel_build.hpp.in "${HMT_PRIVATE_INCLUDE_DIR}/hmt/kernel_build.hpp" @ONLY)

# Makes `target` (a static library of hmtkit's sources) the `isa` variant of its original:
# compiled for that instruction set as module code, without contracted multiply-adds so that
# its numbers are the baseline's bit for bit (FMA was worth 2-7 % of the AVX-512 batch), and
# with Eigen as in the baseline so that what crosses to the library is the same: 16-byte alignment (the same layout of every type)
# and glibc's malloc for its arrays (else Eigen over-allocates by hand for 32 or 64 bytes, and
# an array the module grows, the library frees: a double free).
function(hmt_kernel_variant target isa)
  target_compile_options(${target} PRIVATE ${HMT_ISA_FLAGS_${isa}} -fno-math-errno -ffp-contract=off)
  target_compile_definitions(${target} PRIVATE HMT_KERNEL_MODULE "HMT_KERNEL_ISA=\"${isa}\"" EIGEN_MAX_ALIGN_BYTES=16
                             EIGEN_MALLOC_ALREADY_ALIGNED=1)
  target_include_directories(${target} PRIVATE "${HMT_PRIVATE_INCLUDE_DIR}")
  set_target_properties(${target} PROPERTIES EXCLUDE_FROM_ALL ON POSITION_INDEPENDENT_CODE ON)
endfunction()
