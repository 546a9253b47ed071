#pragma once
// The instruction set the hot kernels run on, chosen once per process at start-up.
//
// The steady batch (forward, inverse, chunked, designs), the design evaluators' value and
// gradient evaluations, the cycle simulations (dynamic, lanes, quasi-static) and the layout
// range circuits are compiled three times: for SSE2 (2 lanes, built into the library), AVX2
// with FMA (4 lanes) and AVX-512 (8 lanes), the last two as kernel modules
// (libhmt_kernel_avx2.so, libhmt_kernel_avx512.so) beside the library. At the first call the
// library takes the widest this CPU runs and this installation has; HMT_ISA=sse2|avx2|avx512
// forces one. The library's functions are unchanged: they forward to the module's copy.
//
// The kernels give the same numbers bit for bit: no kernel contracts multiply-adds
// (-ffp-contract=off), and a lane does what the double does (a division is a division; a
// finished Newton lane is frozen; a cycle lane takes half steps only where it failed itself),
// so that lanes of any width equal the scalar path (docs/library.md).
#include <string>
#include <string_view>
#include <vector>

namespace hmt::kernel {

// The kernel in use: "sse2", "avx2" or "avx512" ("native" in a -march=native build, which has
// that one kernel and no modules).
std::string_view name();
// Its lanes of double per SIMD value (2, 4, 8; a native build's own).
int lanes();
// One line: the kernel in use, how it was chosen, and those this machine could not use.
std::string describe();
// The kernels this CPU can run and this installation has, the built-in one first ("sse2").
std::vector<std::string> available();
// Uses `isa` from now on (for MPI ranks following rank 0, and for tests that compare kernels;
// call it while no kernel runs). Throws std::runtime_error naming it when the CPU cannot run
// it, its module is missing or was built apart from this library.
void select(std::string_view isa);

}  // namespace hmt::kernel
