// mumps_calls: where Ipopt's time goes inside MUMPS. Preloaded into a run, it wraps MUMPS's C
// entry point (dmumps_c) and prints at exit how many calls of each job (analyse, factorise,
// solve) MUMPS served and the wall time they took:
//
//   LD_PRELOAD=build/benchmarks/libmumps_calls.so build/benchmarks/optimise --solver ipopt --no-rates
//
// With the benchmark's `model s` column this splits a design solve into the model, MUMPS and
// Ipopt's own work (docs/benchmarks/optimise-xeon-avx512-2core.txt). Linux (dlsym RTLD_NEXT).
#include <dlfcn.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>

namespace {

// DMUMPS_STRUC_C begins with sym, par, job (dmumps_c.h of MUMPS 5).
struct Head {
  int sym, par, job;
};

constexpr int kJobs = 6;
const char* const kNames[kJobs] = {"initialise", "end", "analyse", "factorise", "solve", "other"};
long calls[kJobs];
double seconds[kJobs];

int slot(int job) {
  switch (job) {
    case -1: return 0;
    case -2: return 1;
    case 1: return 2;
    case 2: return 3;
    case 3: return 4;
    default: return 5;
  }
}

void report() {
  double total = 0;
  for (int k = 0; k < kJobs; ++k) total += seconds[k];
  std::fprintf(stderr, "mumps_calls: %.4f s in MUMPS\n", total);
  for (int k = 0; k < kJobs; ++k)
    if (calls[k]) std::fprintf(stderr, "mumps_calls: %-10s %7ld calls %9.4f s  %8.1f us/call\n", kNames[k], calls[k], seconds[k], 1e6 * seconds[k] / calls[k]);
}

}  // namespace

extern "C" void dmumps_c(void* id) {
  using Entry = void (*)(void*);
  static const Entry real = [] {
    std::atexit(report);
    return reinterpret_cast<Entry>(dlsym(RTLD_NEXT, "dmumps_c"));
  }();
  if (!real) {
    std::fprintf(stderr, "mumps_calls: dmumps_c not found (is the program linked with MUMPS?)\n");
    std::abort();
  }
  const int k = slot(static_cast<const Head*>(id)->job);
  const auto t0 = std::chrono::steady_clock::now();
  real(id);
  seconds[k] += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ++calls[k];
}
