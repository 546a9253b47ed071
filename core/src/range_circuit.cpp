#include "hmt/range_circuit.hpp"

#include <cmath>
#include <limits>

namespace hmt {
namespace {

[[noreturn]] void fail(const std::string& what) { throw std::invalid_argument(what); }

// Solves M·x = b (M n×n row-major, copied); false when singular.
bool solve(std::vector<double> M, int n, std::vector<double>& b) { return detail::lu_solve(M, n, b) != 0.0; }

std::vector<double> transpose(const std::vector<double>& A, int n) {
  std::vector<double> T(A.size());
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) T[std::size_t(j) * std::size_t(n) + std::size_t(i)] = A[std::size_t(i) * std::size_t(n) + std::size_t(j)];
  return T;
}

}  // namespace

RangeCircuit<double> range_circuit(const Topology& t, int range) {
  const int n = int(t.members.size());
  const std::size_t np = t.planetaries.size(), ng = t.gears.size();
  const std::string where = "topology.range '" + t.ranges[std::size_t(range)].name + "'";
  std::vector<double> K;
  if (detail::range_rows(t, range, layout_values(t), K) != n) fail(where + ": its equations do not match its members");
  const auto at = [&](std::vector<double>& A, int i, int j) -> double& { return A[std::size_t(i) * std::size_t(n) + std::size_t(j)]; };
  at(K, n - 1, t.output) = 1.0;  // the output's speed in place of the flow row
  // Member speeds per unit engine speed (α) and per unit output speed (β).
  std::vector<double> alpha(std::size_t(n), 0.0), beta(std::size_t(n), 0.0);
  alpha[std::size_t(n - 2)] = 1.0;
  beta[std::size_t(n - 1)] = 1.0;
  if (!solve(K, n, alpha) || !solve(K, n, beta))
    fail(where + ": the engine alone sets its output speed (a fixed-ratio range), so the units cannot set the ratio");
  RangeCircuit<double> c;
  c.k_1e = alpha[std::size_t(t.pump.shaft)];
  c.k_1o = beta[std::size_t(t.pump.shaft)];
  c.k_2e = alpha[std::size_t(t.motor.shaft)];
  c.k_2o = beta[std::size_t(t.motor.shaft)];

  // The torque rows of a pattern (bits over all elements), and the multipliers for unit
  // torques M_1 = 1 and M_2 = 1: Bᵀ·μ = −τ_ext with τ_ext = −M_1 at the pump's shaft (unit 1
  // takes it) and +M_2 at the motor's. The engine row's multiplier is M_e; the output row's
  // is the torque the output supplies, −M_o.
  const auto coefficient = [&](std::size_t e, bool reverse) {
    if (e < np) return t.planetaries[e].i0() * (reverse ? 1.0 / t.planetaries[e].eta0 : t.planetaries[e].eta0);
    const TopoGear& g = t.gears[e - np];
    return g.ratio / (reverse ? 1.0 / g.eta : g.eta);
  };
  const auto multipliers = [&](const std::vector<bool>& reverse, std::vector<double>& mu1, std::vector<double>& mu2) {
    std::vector<double> B = K;
    for (std::size_t e = 0; e < np + ng; ++e) {
      const double x = coefficient(e, reverse[e]);
      const int row = int(e);
      if (e < np) {
        const TopoPlanetary& p = t.planetaries[e];
        at(B, row, p.sun) = 1.0;
        at(B, row, p.ring) = -x;
        at(B, row, p.carrier) = -(1.0 - x);
      } else {
        const TopoGear& g = t.gears[e - np];
        at(B, row, g.to) = 1.0;
        at(B, row, g.from) = -x;
      }
    }
    const std::vector<double> Bt = transpose(B, n);
    mu1.assign(std::size_t(n), 0.0);
    mu2.assign(std::size_t(n), 0.0);
    mu1[std::size_t(t.pump.shaft)] = 1.0;
    mu2[std::size_t(t.motor.shaft)] = -1.0;
    if (!solve(Bt, n, mu1) || !solve(Bt, n, mu2)) fail(where + ": singular torque equations");
  };

  // Elements that lose (η < 1) and carry torque: the patterns run over these.
  std::vector<bool> reverse(np + ng, false);
  std::vector<double> mu1, mu2;
  multipliers(reverse, mu1, mu2);
  double scale = 0.0;
  for (std::size_t e = 0; e < np + ng; ++e) scale = std::max({scale, std::abs(mu1[e]), std::abs(mu2[e])});
  std::vector<std::size_t> active;
  for (std::size_t e = 0; e < np + ng; ++e) {
    const double eta = e < np ? t.planetaries[e].eta0 : t.gears[e - np].eta;
    if (eta < 1.0 && std::max(std::abs(mu1[e]), std::abs(mu2[e])) > 1e-12 * scale) active.push_back(e);
  }
  if (active.size() > 16)
    fail(where + ": " + std::to_string(active.size()) + " lossy elements carry torque; at most 16 are tabulated");
  auto table = std::make_shared<RangeTable>();
  for (std::size_t e : active) {
    RangeElement el;
    if (e < np) {
      const TopoPlanetary& p = t.planetaries[e];
      el.name = p.name;
      el.s_e = alpha[std::size_t(p.sun)] - alpha[std::size_t(p.carrier)];
      el.s_o = beta[std::size_t(p.sun)] - beta[std::size_t(p.carrier)];
      el.sign_factor = -1.0;  // power into the set in the carrier frame: −T_s·(ω_s − ω_c)
    } else {
      const TopoGear& g = t.gears[e - np];
      el.name = g.name;
      el.s_e = alpha[std::size_t(g.from)];
      el.s_o = beta[std::size_t(g.from)];
      el.sign_factor = g.ratio > 0 ? 1.0 : -1.0;  // −T_from·ω_from with T_from = −(k/η^w)·T_to
    }
    table->elements.push_back(el);
  }
  const std::size_t m = active.size();
  table->patterns.resize(std::size_t(1) << m);
  for (std::size_t bits = 0; bits < table->patterns.size(); ++bits) {
    std::fill(reverse.begin(), reverse.end(), false);
    for (std::size_t j = 0; j < m; ++j) reverse[active[j]] = (bits >> j) & 1u;
    multipliers(reverse, mu1, mu2);
    RangePattern& p = table->patterns[bits];
    p.c_e1 = mu1[std::size_t(n - 2)];
    p.c_e2 = mu2[std::size_t(n - 2)];
    p.c_o1 = -mu1[std::size_t(n - 1)];
    p.c_o2 = -mu2[std::size_t(n - 1)];
    for (std::size_t j = 0; j < m; ++j) {
      const std::size_t e = active[j];
      const double x = coefficient(e, reverse[e]);
      // Loss = −(torques of the element on its members · their speeds), per unit row torque.
      double l_e, l_o;
      if (e < np) {
        const TopoPlanetary& q = t.planetaries[e];
        const auto lin = [&](const std::vector<double>& w) {
          return -(w[std::size_t(q.sun)] - x * w[std::size_t(q.ring)] - (1.0 - x) * w[std::size_t(q.carrier)]);
        };
        l_e = lin(alpha);
        l_o = lin(beta);
      } else {
        const TopoGear& g = t.gears[e - np];
        const auto lin = [&](const std::vector<double>& w) { return -(w[std::size_t(g.to)] - x * w[std::size_t(g.from)]); };
        l_e = lin(alpha);
        l_o = lin(beta);
      }
      p.g1.push_back(mu1[e]);
      p.g2.push_back(mu2[e]);
      p.l_e.push_back(l_e);
      p.l_o.push_back(l_o);
    }
  }
  c.table = std::move(table);
  return c;
}

int range_pattern(const RangeTable& t, double M_1, double M_2, double w_e, double w_o, double w_1, double w_2) {
  const std::size_t m = t.elements.size();
  if (m == 0) return 0;
  const double idle = 1e-12 * (std::abs(M_1 * w_1) + std::abs(M_2 * w_2)) + 1e-300;
  unsigned bits = 0;
  for (std::size_t it = 0; it < m + 2; ++it) {
    const RangePattern& p = t.patterns[bits];
    unsigned next = bits;
    for (std::size_t j = 0; j < m; ++j) {
      const RangeElement& e = t.elements[j];
      const double P = e.sign_factor * (p.g1[j] * M_1 + p.g2[j] * M_2) * (e.s_e * w_e + e.s_o * w_o);
      if (std::abs(P) <= idle) continue;
      if (P < 0) next |= 1u << j;
      else next &= ~(1u << j);
    }
    if (next == bits) break;
    bits = next;
  }
  return int(bits);
}

RangeSet range_set(const Topology& t) {
  RangeSet s;
  s.pump = t.pump;
  s.motor = t.motor;
  const RangeAnalysis a = analyse_ranges(t);
  for (std::size_t r = 0; r < t.ranges.size(); ++r) {
    s.names.push_back(t.ranges[r].name);
    s.circuits.push_back(range_circuit(t, int(r)));
    s.ratio_min.push_back(a.ranges[r].ratio_min);
    s.ratio_max.push_back(a.ranges[r].ratio_max);
  }
  s.boundary = shift_boundaries(t, a);
  return s;
}

std::vector<double> shift_boundaries(const Topology& t, const RangeAnalysis& a) {
  std::vector<double> out;
  for (std::size_t r = 0; r + 1 < t.ranges.size(); ++r) {
    double b = a.ranges[r].ratio_max;
    for (const ShiftPoint& sp : a.shifts)
      if (sp.from == t.ranges[r].name && sp.synchronous && std::abs(sp.ratio) > 1e-12) b = sp.ratio;
    out.push_back(b);
  }
  out.push_back(std::numeric_limits<double>::infinity());
  return out;
}

int scheduled_range(const RangeSet& s, double ratio) {
  for (std::size_t r = 0; r < s.boundary.size(); ++r)
    if (ratio <= s.boundary[r]) return int(r);
  return int(s.boundary.size()) - 1;
}

bool within_travel(const RangeSet& s, double eps_1, double eps_2) {
  constexpr double tol = 1e-9;
  return eps_1 >= s.pump.eps_min - tol && eps_1 <= s.pump.eps_max + tol && eps_2 >= s.motor.eps_min - tol &&
         eps_2 <= s.motor.eps_max + tol;
}

OperatingPoint<double> solve_in_range(const RangeSet& s, int r, const Transmission<double>& units, double omega_e, double omega_o,
                                      Load load, double target, const SolverOptions& o) {
  OperatingPoint<double> op = with_circuit_kernel(s.circuits[std::size_t(r)], units.unit_1, units.unit_2, units.fluid, units.limits, o,
                                                  [&](const auto& k) { return k.inverse(omega_e, omega_o, load, target); });
  const int st = int(op.status);
  if (!(st & status::unsolved) && !(st & status::eps_range) && !within_travel(s, op.eps_1, op.eps_2))
    op.status = double(st | status::eps_range);
  return op;
}

OperatingPoint<double> solve_chosen(const RangeSet& s, RangeChoice choice, const Transmission<double>& units, double omega_e,
                                    double omega_o, Load load, double target, const SolverOptions& o, int* range) {
  const double ratio = omega_o / omega_e;
  const int scheduled = scheduled_range(s, ratio);
  OperatingPoint<double> best = solve_in_range(s, scheduled, units, omega_e, omega_o, load, target, o);
  int best_r = scheduled;
  // Best efficiency: a feasible point before one with flags, the higher η among feasible
  // ones, the lower |Δp| among flagged ones; an unsolved point last.
  const auto rank = [](const OperatingPoint<double>& op) {
    const int st = int(op.status);
    return st == status::ok ? 0 : (st & status::unsolved) ? 2 : 1;
  };
  const auto better = [&](const OperatingPoint<double>& a, const OperatingPoint<double>& b) {
    const int ra = rank(a), rb = rank(b);
    if (ra != rb) return ra < rb;
    if (ra == 0) return a.eta > b.eta;
    if (ra == 1) return std::abs(a.dp) < std::abs(b.dp);
    return false;
  };
  if (choice == RangeChoice::best_efficiency)
    for (int r = 0; r < int(s.circuits.size()); ++r) {
      if (r == scheduled || !(ratio >= s.ratio_min[std::size_t(r)] - 1e-12 && ratio <= s.ratio_max[std::size_t(r)] + 1e-12)) continue;
      const OperatingPoint<double> op = solve_in_range(s, r, units, omega_e, omega_o, load, target, o);
      if (better(op, best)) {
        best = op;
        best_r = r;
      }
    }
  if (range) *range = (int(best.status) & status::unsolved) ? -1 : best_r;
  return best;
}

std::vector<double> range_element_losses(const RangeCircuit<double>& c, double M_1, double M_2, double w_e, double w_o) {
  const RangeTable& t = *c.table;
  const UnitSpeeds<double> w = unit_speeds(c, w_e, w_o);
  const RangePattern& p = t.patterns[std::size_t(range_pattern(t, M_1, M_2, w_e, w_o, w.omega_1, w.omega_2))];
  std::vector<double> out;
  for (std::size_t j = 0; j < t.elements.size(); ++j)
    out.push_back((p.g1[j] * M_1 + p.g2[j] * M_2) * (p.l_e[j] * w_e + p.l_o[j] * w_o));
  return out;
}

}  // namespace hmt
