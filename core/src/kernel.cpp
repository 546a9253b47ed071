#include "hmt/kernel.hpp"

#include <dlfcn.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <mutex>
#include <stdexcept>
#include <string>

#include "hmt/detail/kernel_table.hpp"
#include "hmt/kernel_build.hpp"

namespace hmt::kernel {
namespace {

using detail::Table;

// The kernel built into the library: SSE2 in the default build; in a -march=native build
// (HMT_NATIVE, no modules) this machine's, named "native".
#if defined(__AVX__)
constexpr const char* kBuiltIn = "native";
#else
constexpr const char* kBuiltIn = "sse2";
#endif
constexpr const char* kIsas[] = {kBuiltIn, "avx2", "avx512"};

int lanes_of(std::string_view isa) { return isa == "avx512" ? 8 : isa == "avx2" ? 4 : isa == kBuiltIn ? kLanes : 2; }

// The static name of a known kernel; nullptr for an unknown one.
const char* known(std::string_view isa) {
  for (const char* k : kIsas)
    if (isa == k) return k;
  return nullptr;
}

// What the module of each ISA is compiled for (-march=x86-64-v3 and -v4).
bool cpu_runs(std::string_view isa) {
  __builtin_cpu_init();
  if (isa == kBuiltIn) return true;
  const bool v3 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("bmi2");
  if (isa == "avx2") return v3;
  return v3 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
         __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512cd");
}

bool built_with(std::string_view isa) {
  // HMT_KERNEL_MODULES is a CMake list ("avx2;avx512").
  std::string_view list = HMT_KERNEL_MODULES;
  while (!list.empty()) {
    const auto end = list.find(';');
    if (list.substr(0, end) == isa) return true;
    if (end == std::string_view::npos) break;
    list.remove_prefix(end + 1);
  }
  return isa == kBuiltIn;
}

std::string directory_of(const std::string& file) {
  const auto slash = file.rfind('/');
  return slash == std::string::npos ? std::string(".") : file.substr(0, slash);
}

// Where this library's modules are: HMT_KERNEL_DIR, else hmtkit-kernels/ beside the binary
// holding the library (a Python wheel), else the build tree's folder for a binary inside the
// build tree, else <libdir>/hmtkit of the prefix the binary is installed in (bin/ beside it,
// wherever the prefix was moved), else the prefix the build was configured for.
std::string module_path(std::string_view isa) {
  const std::string file = "libhmt_kernel_" + std::string(isa) + ".so";
  if (const char* d = std::getenv("HMT_KERNEL_DIR"); d && *d) return std::string(d) + "/" + file;
  Dl_info info{};
  std::string self;
  if (dladdr(reinterpret_cast<void*>(&cpu_runs), &info) && info.dli_fname) {
    char* real = realpath(info.dli_fname, nullptr);
    self = real ? real : info.dli_fname;
    std::free(real);
  }
  const std::string beside = directory_of(self) + "/hmtkit-kernels/" + file;
  if (!self.empty() && access(beside.c_str(), R_OK) == 0) return beside;
  const std::string build = HMT_BUILD_DIR;
  if (!self.empty() && self.compare(0, build.size() + 1, build + "/") == 0) return std::string(HMT_KERNEL_BUILD_DIR) + "/" + file;
  const std::string prefixed = directory_of(self) + "/../" HMT_KERNEL_INSTALL_LIBDIR "/hmtkit/" + file;
  if (!self.empty() && access(prefixed.c_str(), R_OK) == 0) return prefixed;
  return std::string(HMT_KERNEL_INSTALL_DIR) + "/" + file;
}

struct Choice {
  const Table* table = nullptr;  // nullptr: the built-in kernel
  const char* isa = kBuiltIn;
  std::string how;  // how it was chosen, and what could not be used
};

// The module of `isa` (not sse2), or an error message.
const Table* load(std::string_view isa, std::string& error) {
  const std::string path = module_path(isa);
  void* h = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!h) {
    const char* e = dlerror();
    error = "kernel module " + path + " not loaded: " + (e ? e : "unknown error");
    return nullptr;
  }
  using Entry = const Table* (*)();
  auto entry = reinterpret_cast<Entry>(dlsym(h, "hmt_kernel_table"));
  const Table* t = entry ? entry() : nullptr;
  if (!t || t->abi != detail::abi_signature() || std::string_view(t->isa) != isa) {
    error = "kernel module " + path + " was built apart from this library (another version or build)";
    return nullptr;  // kept open: unloading code that may have run is not worth the risk
  }
  return t;
}

// The module of a kernel this CPU runs and this build has, or nullptr (and why in `error`
// when its module would not load).
const Table* usable(const char* isa, std::string& error) {
  return cpu_runs(isa) && built_with(isa) ? load(isa, error) : nullptr;
}

// `isa` as asked for, or an exception that says why it cannot run.
Choice choose(std::string_view isa, std::string how) {
  const char* k = known(isa);
  if (!k) throw std::runtime_error("HMT_ISA = \"" + std::string(isa) + "\": must be " + std::string(kBuiltIn) + ", avx2 or avx512");
  if (!cpu_runs(k)) throw std::runtime_error("kernel " + std::string(k) + ": this CPU cannot run it");
  if (!built_with(k)) throw std::runtime_error("kernel " + std::string(k) + ": this build has no module for it");
  Choice c{nullptr, k, std::move(how)};
  if (k != kBuiltIn) {
    std::string error;
    c.table = load(k, error);
    if (!c.table) throw std::runtime_error(error);
  }
  return c;
}

// The widest kernel this CPU runs and this installation has; why wider ones were passed over.
Choice choose_default() {
  Choice best{nullptr, kBuiltIn, "built in"};
  std::string passed;
  for (const char* isa : {"avx512", "avx2"}) {
    std::string error;
    if (const Table* t = usable(isa, error)) {
      best = {t, isa, "the widest this CPU runs"};
      break;
    }
    if (!error.empty()) passed += (passed.empty() ? "" : "; ") + error;
  }
  if (!passed.empty()) best.how += " (" + passed + ")";
  return best;
}

std::once_flag g_once;
std::mutex g_mutex;
Choice g_choice;                          // under g_mutex
std::atomic<const Table*> g_table{nullptr};

void install(Choice c) {
  std::lock_guard lock(g_mutex);
  g_table.store(c.table, std::memory_order_release);
  g_choice = std::move(c);
}

void init() {
  std::call_once(g_once, [] {
    const char* forced = std::getenv("HMT_ISA");
    // A bad HMT_ISA throws: the next call tries again and throws again.
    install(forced && *forced ? choose(forced, "forced by HMT_ISA") : choose_default());
  });
}

}  // namespace

namespace detail {
const Table* active() {
  init();
  return g_table.load(std::memory_order_acquire);
}
}  // namespace detail

std::string_view name() {
  init();
  std::lock_guard lock(g_mutex);
  return g_choice.isa;
}

int lanes() {
  return lanes_of(name());
}

std::string describe() {
  init();
  std::lock_guard lock(g_mutex);
  return std::string(g_choice.isa) + " (" + std::to_string(lanes_of(g_choice.isa)) + " lanes; " + g_choice.how + ")";
}

std::vector<std::string> available() {
  std::vector<std::string> r{kBuiltIn};
  for (const char* isa : {"avx2", "avx512"}) {
    std::string error;
    if (usable(isa, error)) r.emplace_back(isa);
  }
  return r;
}

void select(std::string_view isa) {
  Choice c = choose(isa, "selected");
  std::call_once(g_once, [] {});  // a selection before the first call stands for it
  install(std::move(c));
}

}  // namespace hmt::kernel
