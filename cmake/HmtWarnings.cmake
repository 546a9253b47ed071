# Common compile settings for hmtkit's own targets.
add_library(hmt_options INTERFACE)
# -Wno-psabi: the lanes (64-byte vectors) never cross a boundary built for another instruction set.
target_compile_options(hmt_options INTERFACE -Wall -Wextra -Wpedantic -Wno-unused-parameter -Wno-psabi)
if(HMT_NATIVE)
  target_compile_options(hmt_options INTERFACE -march=native)
endif()

# Sanitizer builds (scripts/sanitize.sh, scripts/tsan.sh): HMT_SANITIZE is a -fsanitize list,
# e.g. "address,undefined" or "thread"; every finding aborts the test that made it.
set(HMT_SANITIZE "" CACHE STRING "Sanitizers for hmtkit's own code (-fsanitize=...), e.g. address,undefined")
# Kernels are not force-inlined there: instrumenting them fully inlined is what compiles slowly.
if(HMT_SANITIZE)
  set(_hmt_san -fsanitize=${HMT_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_compile_options(hmt_options INTERFACE ${_hmt_san})
  target_compile_definitions(hmt_options INTERFACE HMT_NO_FORCE_INLINE)
  target_link_options(hmt_options INTERFACE ${_hmt_san})
endif()
# Coverage instrumentation for the libFuzzer targets (tests/fuzz/), on top of the sanitizers:
# only the code the fuzzers exercise (the readers), so the rest compiles as fast as without.
option(HMT_FUZZ "Build the libFuzzer targets of tests/fuzz (clang)" OFF)
function(hmt_fuzz_instrument target)
  if(HMT_FUZZ)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link)
  endif()
endfunction()

# Precompiled third-party headers (Eigen, Ceres' Jet, JSON, TOML, CLI11, Catch2): parsing them
# is half of a typical translation unit's compile time. The PCH is private to each target; the
# installed headers' self-sufficiency is checked by the example project that builds against them.
option(HMT_PCH "Precompile the heavy third-party headers of hmtkit's own targets" ON)
function(hmt_precompile target)
  if(HMT_PCH)
    target_precompile_headers(${target} PRIVATE ${ARGN})
  endif()
endfunction()
