#pragma once
// Random designs and operating points for the property tests (fixed seeds).
#include <cmath>
#include <random>
#include <string>

#include "hmt/kernel.hpp"
#include "hmt/steady_state.hpp"
#include "hmt/units.hpp"

namespace hmt::test {

// Sanitizer builds (scripts/sanitize.sh, HMT_SANITIZED) run the four longest tests on fewer
// cases — the same code paths, under a minute each instead of several.
#ifdef HMT_SANITIZED
inline constexpr bool kSanitized = true;
#else
inline constexpr bool kSanitized = false;
#endif

inline double rel_err(double a, double b, double scale = 0.0) {
  return std::abs(a - b) / std::max({std::abs(a), std::abs(b), scale, 1e-300});
}

// Restores the process's kernel (hmt/kernel.hpp) when a test that selects others ends.
struct KernelGuard {
  std::string was{kernel::name()};
  KernelGuard() = default;
  KernelGuard(const KernelGuard&) = delete;
  KernelGuard& operator=(const KernelGuard&) = delete;
  ~KernelGuard() { kernel::select(was); }
};

struct Rng {
  std::mt19937_64 g;
  explicit Rng(unsigned long long seed) : g(seed) {}
  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(g); }
  bool coin() { return uniform(0, 1) < 0.5; }
};

enum class LossKind { lossless, constant, pourmovahed, schloesser, mccandlish_dorey, polynomial };

inline LossModel<double> random_loss(Rng& r, LossKind k) {
  switch (k) {
    case LossKind::lossless: return Lossless{};
    case LossKind::constant: return ConstantEfficiency<double>{r.uniform(0.8, 0.99), r.uniform(0.8, 0.99)};
    case LossKind::pourmovahed:
      // Around the published 107 cm³/rev set, with turbulent leakage switched on.
      return Pourmovahed<double>{4.26e-9 * r.uniform(0.3, 2.0), r.uniform(0.0, 2e-4), 23.5e3 * r.uniform(0.3, 2.0),
                                 53.7e-3 * r.uniform(0.3, 1.5), 53.6 * r.uniform(0.3, 1.5)};
    case LossKind::schloesser:
      return Schloesser<double>{4.26e-9 * r.uniform(0.3, 2.0), r.uniform(0.0, 2e-4), 23.5e3 * r.uniform(0.3, 2.0),
                                53.7e-3 * r.uniform(0.3, 1.5), 53.6 * r.uniform(0.3, 1.5)};
    case LossKind::mccandlish_dorey:
      return McCandlishDorey<double>{4.26e-9 * r.uniform(0.3, 2.0), r.uniform(0.0, 2.0), 23.5e3 * r.uniform(0.3, 2.0),
                                     53.7e-3 * r.uniform(0.3, 1.5), r.uniform(0.0, 5.0)};
    case LossKind::polynomial: {
      // A positive second-order polynomial (100 cm³/rev scale): leakage ~ p(1 + n), torque ~ 3 + 2p + n².
      Polynomial<double> m = zero_polynomial<double>(2, 100 * units::cm3_per_rev);
      m.flow = {r.uniform(0.5, 2.0), r.uniform(0.0, 0.2), r.uniform(0.0, 0.5), r.uniform(0.0, 0.3)};  // Q_100 Q_200 Q_110 Q_101
      m.torque[0] = r.uniform(1, 5);    // M_000
      m.torque[1] = r.uniform(1, 3);    // M_100
      m.torque[2] = r.uniform(0, 2);    // M_010
      m.torque[7] = r.uniform(0, 1);    // M_020
      return m;
    }
  }
  return Lossless{};
}

inline Transmission<double> random_transmission(Rng& r, bool output_coupled, LossKind k, bool gear_losses) {
  Transmission<double> t;
  GearEfficiencies<double> eta;
  if (gear_losses) eta = {r.uniform(0.95, 1.0), r.uniform(0.95, 1.0), r.uniform(0.95, 1.0)};
  if (output_coupled) {
    OutputCoupled<double> c{r.uniform(0.6, 1.6), r.uniform(0.5, 2.0), r.uniform(0.5, 2.0)};
    c.eta = eta;
    t.circuit = c;
  } else {
    InputCoupled<double> c{r.uniform(0.6, 1.6), r.uniform(0.3, 0.8), r.uniform(0.3, 1.0)};
    c.eta = eta;
    t.circuit = c;
  }
  t.unit_1 = {r.uniform(40, 200) * units::cm3_per_rev, random_loss(r, k)};
  t.unit_2 = {r.uniform(40, 250) * units::cm3_per_rev, random_loss(r, k)};
  t.fluid = {r.uniform(0.015, 0.05), r.uniform(840, 890), r.uniform(1.2e9, 1.8e9)};
  return t;
}

// The thesis transmissions (tables 4.1, 4.2): 100 and 200 cm³/rev units.
inline Transmission<double> thesis_transmission(bool output_coupled, LossModel<double> loss = Lossless{}) {
  Transmission<double> t;
  if (output_coupled) t.circuit = OutputCoupled<double>{1.0, 1.0, 1.0};
  else t.circuit = InputCoupled<double>{1.0, 0.5, 0.5};
  t.unit_1 = {100 * units::cm3_per_rev, loss};
  t.unit_2 = {200 * units::cm3_per_rev, loss};
  t.fluid = {0.0278, 870, 1.5e9};
  return t;
}

inline bool is_output_coupled(const Transmission<double>& t) {
  return std::holds_alternative<OutputCoupled<double>>(t.circuit);
}

}  // namespace hmt::test
