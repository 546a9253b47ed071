#include "hmt/topology.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace hmt {
namespace {

// Small dense matrices (a few dozen members). Not Eigen's dynamic matrices: hmt_core is built
// for this machine's vector width (-march=native), and its instantiations of Eigen's
// dynamic-size templates would be bound by the dynamic linker into Ceres, which Debian built
// with another alignment (a malloc/free mismatch inside Ceres' covariance).
struct MatrixXd {
  int r = 0, c = 0;
  std::vector<double> a;
  MatrixXd(int rows, int cols) : r(rows), c(cols), a(std::size_t(rows) * std::size_t(cols), 0.0) {}
  static MatrixXd Zero(int rows, int cols) { return MatrixXd(rows, cols); }
  double& operator()(int i, int j) { return a[std::size_t(i) * std::size_t(c) + std::size_t(j)]; }
  double operator()(int i, int j) const { return a[std::size_t(i) * std::size_t(c) + std::size_t(j)]; }
  int rows() const { return r; }


  MatrixXd transpose() const {
    MatrixXd t(c, r);
    for (int i = 0; i < r; ++i)
      for (int j = 0; j < c; ++j) t(j, i) = (*this)(i, j);
    return t;
  }
};

// Gaussian elimination with partial pivoting of a square matrix: the determinant, and the
// solution of A·x = b when b is given (false when singular).
double eliminate(MatrixXd A, std::vector<double>* b) {
  const int n = A.rows();
  double det = 1.0;
  for (int k = 0; k < n; ++k) {
    int p = k;
    for (int i = k + 1; i < n; ++i)
      if (std::abs(A(i, k)) > std::abs(A(p, k))) p = i;
    if (A(p, k) == 0.0) return 0.0;
    if (p != k) {
      for (int j = 0; j < n; ++j) std::swap(A(k, j), A(p, j));
      if (b) std::swap((*b)[std::size_t(k)], (*b)[std::size_t(p)]);
      det = -det;
    }
    det *= A(k, k);
    for (int i = k + 1; i < n; ++i) {
      const double l = A(i, k) / A(k, k);
      if (l == 0.0) continue;
      for (int j = k; j < n; ++j) A(i, j) -= l * A(k, j);
      if (b) (*b)[std::size_t(i)] -= l * (*b)[std::size_t(k)];
    }
  }
  if (b)
    for (int i = n - 1; i >= 0; --i) {
      double s = (*b)[std::size_t(i)];
      for (int j = i + 1; j < n; ++j) s -= A(i, j) * (*b)[std::size_t(j)];
      (*b)[std::size_t(i)] = s / A(i, i);
    }
  return det;
}

// Rank by elimination with full pivoting; pivots below tol·(largest entry) count as zero.
int rank_of(MatrixXd A, double tol) {
  double scale = 0.0;
  for (double x : A.a) scale = std::max(scale, std::abs(x));
  if (scale == 0.0) return 0;
  int rank = 0;
  std::vector<bool> used(std::size_t(A.c), false);
  for (int k = 0; k < A.rows(); ++k) {
    int pi = -1, pj = -1;
    double best = tol * scale;
    for (int i = k; i < A.rows(); ++i)
      for (int j = 0; j < A.c; ++j)
        if (!used[std::size_t(j)] && std::abs(A(i, j)) > best) {
          best = std::abs(A(i, j));
          pi = i;
          pj = j;
        }
    if (pi < 0) break;
    for (int j = 0; j < A.c; ++j) std::swap(A(k, j), A(pi, j));
    used[std::size_t(pj)] = true;
    ++rank;
    for (int i = k + 1; i < A.rows(); ++i) {
      const double l = A(i, pj) / A(k, pj);
      for (int j = 0; j < A.c; ++j) A(i, j) -= l * A(k, j);
    }
  }
  return rank;
}

[[noreturn]] void fail(const std::string& what) { throw std::invalid_argument(what); }

// The rows of a range (detail::range_rows; the flow row's coefficients are set by the caller).
MatrixXd rows_of(const Topology& t, int range) {
  const int n = int(t.members.size());
  std::vector<double> A;
  const int m = detail::range_rows(t, range, layout_values(t), A);
  MatrixXd M(m, n);
  M.a = std::move(A);
  return M;
}

// Zero of the linear function f(σ) = f0 + (f1 − f0)·σ on [0, 1], if any (not identically zero).
bool zero_on_segment(double f0, double f1, double& sigma) {
  if (f0 == 0.0 && f1 == 0.0) return false;
  if (f0 == 0.0) { sigma = 0.0; return true; }
  if (f1 == 0.0) { sigma = 1.0; return true; }
  if ((f0 < 0) == (f1 < 0)) return false;
  sigma = f0 / (f0 - f1);
  return true;
}

}  // namespace

int Topology::member(const std::string& name) const {
  if (name == "ground") return kGround;
  for (std::size_t k = 0; k < members.size(); ++k)
    if (members[k] == name) return int(k);
  return -2;
}

void Topology::validate() const {
  const int n = int(members.size());
  if (n == 0) fail("topology.members: no members");
  for (std::size_t i = 0; i < members.size(); ++i)
    for (std::size_t j = i + 1; j < members.size(); ++j)
      if (members[i] == members[j]) fail("topology.members: '" + members[i] + "' is named twice");
  const auto in_range = [&](int k, const std::string& where) {
    if (k < 0 || k >= n) fail(where + ": not a member");
  };
  in_range(input, "topology.input");
  in_range(output, "topology.output");
  if (input == output) fail("topology.output: the output cannot be the engine's shaft");
  in_range(pump.shaft, "topology.unit '" + pump.name + "'");
  in_range(motor.shaft, "topology.unit '" + motor.name + "'");
  for (const TopoPlanetary& p : planetaries) {
    const std::string w = "topology.planetary '" + p.name + "'";
    in_range(p.sun, w + ": sun");
    in_range(p.carrier, w + ": carrier");
    in_range(p.ring, w + ": ring");
    if (p.sun == p.carrier || p.sun == p.ring || p.carrier == p.ring) fail(w + ": sun, carrier and ring must be three members");
    // Assembly: single planets need z_r − z_s even and (z_s + z_r)/N whole; double planets
    // (z_r − z_s)/N whole (equally spaced planet pairs).
    switch (p.tooth_fault()) {
      case TopoPlanetary::ToothFault::none: break;
      case TopoPlanetary::ToothFault::order: fail(w + ": needs 0 < z_sun < z_ring");
      case TopoPlanetary::ToothFault::planets: fail(w + ": planets must be at least 1");
      case TopoPlanetary::ToothFault::odd_difference: fail(w + ": z_ring − z_sun must be even (single planets)");
      case TopoPlanetary::ToothFault::spacing:
        fail(w + ": z_sun + z_ring = " + std::to_string(p.z_sun + p.z_ring) + " is not a multiple of planets = " + std::to_string(p.planets) +
             ": the planets cannot be assembled equally spaced");
      case TopoPlanetary::ToothFault::double_spacing:
        fail(w + ": z_ring − z_sun is not a multiple of planets (double planets cannot be assembled)");
    }
    if (!(p.eta0 > 0 && p.eta0 <= 1)) fail(w + ": eta0 must be in (0, 1]");
  }
  for (const TopoGear& g : gears) {
    const std::string w = "topology.gear '" + g.name + "'";
    in_range(g.from, w + ": from");
    in_range(g.to, w + ": to");
    if (g.from == g.to) fail(w + ": from and to are one member");
    if (!(std::isfinite(g.ratio) && g.ratio != 0.0)) fail(w + ": ratio must be a finite non-zero number");
    if (!(g.eta > 0 && g.eta <= 1)) fail(w + ": eta must be in (0, 1]");
  }
  for (const TopoClutch& c : clutches) {
    const std::string w = "topology.clutch '" + c.name + "'";
    in_range(c.a, w + ": a");
    if (c.b != kGround) in_range(c.b, w + ": b");
    if (c.a == c.b) fail(w + ": joins member '" + members[std::size_t(c.a)] + "' to itself");
  }
  if (ranges.empty()) fail("topology.range: no ranges");
  for (std::size_t r = 0; r < ranges.size(); ++r) {
    const TopoRange& g = ranges[r];
    const std::string w = "topology.range '" + g.name + "'";
    for (std::size_t i = 0; i < g.engaged.size(); ++i) {
      if (g.engaged[i] < 0 || g.engaged[i] >= int(clutches.size())) fail(w + ": engages an unknown clutch");
      for (std::size_t j = i + 1; j < g.engaged.size(); ++j)
        if (g.engaged[i] == g.engaged[j]) fail(w + ": engages '" + clutches[std::size_t(g.engaged[i])].name + "' twice");
    }
    // Degrees of freedom: the element and clutch rows must leave exactly two (engine, hydrostatic ratio).
    const MatrixXd A = rows_of(*this, int(r));
    MatrixXd C(A.rows() - 2, n);
    for (int i = 0; i < C.rows(); ++i)
      for (int j = 0; j < n; ++j) C(i, j) = A(i, j);
    const int rank = rank_of(C, 1e-10);
    const int dof = n - rank;
    if (C.rows() > rank)
      fail(w + ": the engaged clutches are redundant (" + std::to_string(C.rows() - rank) +
           " of its equations repeat the others): a clutch too many, or one that locks an element twice");
    if (dof != 2)
      fail(w + ": leaves " + std::to_string(dof) + " degrees of freedom, needs 2 (the engine and the hydrostatic ratio)" +
           (dof > 2 ? ": a member is free (neutral) — engage another clutch" : ""));
    const RangeKinematics k = range_kinematics(*this, int(r));
    if (k.den_a == 0.0 && k.den_b == 0.0) fail(w + ": the hydrostatic units do not set the ratio (their speeds are fixed by the engine)");
  }
}

Topology one_range_topology(const OutputCoupled<double>& c, double D_1, double D_2) {
  Topology t;
  t.members = {"e", "s", "r", "p", "m", "out"};
  t.input = 0;
  t.output = 5;
  const TopoPlanetary g{"PG", 1, 0, 2, 40, 80, 3, false, 1.0};
  const double i0 = g.i0(), g_s = c.k_p / (1.0 - i0), g_r = -c.k_mp / (g_s * i0);
  t.planetaries = {g};
  t.gears = {{"sun_pump", 1, 3, g_s, c.eta.eta_1}, {"out_ring", 5, 2, g_r, c.eta.eta_mech}, {"out_motor", 5, 4, 1.0 / c.k_hm, c.eta.eta_2}};
  t.ranges = {{"1", {}, {}}};
  t.pump = {"pump", 3, -1.0, 1.0};
  t.motor = {"motor", 4, 0.0, 1.0};
  t.D_1 = D_1;
  t.D_2 = D_2;
  return t;
}

Topology one_range_topology(const InputCoupled<double>& c, double D_1, double D_2) {
  Topology t;
  t.members = {"e", "p", "m", "s", "r", "out"};
  t.input = 0;
  t.output = 5;
  const TopoPlanetary g{"PG", 3, 5, 4, 40, 80, 3, false, 1.0};
  const double i0 = g.i0(), g_s = c.k_hm * (1.0 - i0), g_r = -c.k_m * (1.0 - i0) / i0;
  t.planetaries = {g};
  t.gears = {{"pump_drive", 0, 1, c.k_p, c.eta.eta_1}, {"motor_sun", 2, 3, g_s, c.eta.eta_2}, {"engine_ring", 0, 4, g_r, c.eta.eta_mech}};
  t.ranges = {{"1", {}, {}}};
  t.pump = {"pump", 1, -1.0, 1.0};
  t.motor = {"motor", 2, 0.0, 1.0};
  t.D_1 = D_1;
  t.D_2 = D_2;
  return t;
}

LayoutValues<double> layout_values(const Topology& t) {
  LayoutValues<double> v;
  for (const TopoPlanetary& p : t.planetaries) v.i0.push_back(p.i0());
  for (const TopoGear& g : t.gears) v.ratio.push_back(g.ratio);
  v.D_1 = t.D_1;
  v.D_2 = t.D_2;
  return v;
}

RangeKinematics range_kinematics(const Topology& t, int range) {
  const int n = int(t.members.size());
  const int m = int(rows_of(t, range).rows());
  if (m != n) fail("topology.range '" + t.ranges[std::size_t(range)].name + "': " + std::to_string(m) + " equations for " +
                   std::to_string(n) + " members");
  return range_coefficients(t, range, layout_values(t));
}

void find_idle_members(Topology& t) {
  const int n = int(t.members.size());
  const std::vector<int> ports = {t.input, t.output, t.pump.shaft, t.motor.shaft};
  for (int k : ports)
    if (k < 0 || k >= n) return;  // validate() reports it
  for (std::size_t r = 0; r < t.ranges.size(); ++r) {
    t.ranges[r].idle.clear();
    // The mechanical rows (no engine or flow row), and the same with the ports held.
    const auto mechanical = [&] {
      const MatrixXd A = rows_of(t, int(r));
      MatrixXd C(A.rows() - 2, n);
      for (int i = 0; i < C.rows(); ++i)
        for (int j = 0; j < n; ++j) C(i, j) = A(i, j);
      return C;
    };
    const auto with_rows = [&](const MatrixXd& C, const std::vector<int>& pins) {
      MatrixXd D(C.rows() + int(pins.size()), n);
      for (int i = 0; i < C.rows(); ++i)
        for (int j = 0; j < n; ++j) D(i, j) = C(i, j);
      for (std::size_t i = 0; i < pins.size(); ++i) D(C.rows() + int(i), pins[i]) = 1.0;
      return D;
    };
    for (int k = 0; k < n; ++k) {
      if (std::find(ports.begin(), ports.end(), k) != ports.end()) continue;
      const MatrixXd C = mechanical();
      const int rank = rank_of(C, 1e-10);
      if (n - rank <= 2) break;
      // Pinning k must remove a freedom without touching the ports: ω_k is free with the
      // rows alone, and still free with the port speeds held (so the ports do not see it).
      std::vector<int> with_ports = ports;
      const int rank_ports = rank_of(with_rows(C, ports), 1e-10);
      with_ports.push_back(k);
      if (rank_of(with_rows(C, {k}), 1e-10) == rank + 1 && rank_of(with_rows(C, with_ports), 1e-10) == rank_ports + 1)
        t.ranges[r].idle.push_back(k);
    }
  }
}

std::vector<double> member_speeds(const Topology& t, int range, double omega_e, double eps_1, double eps_2) {
  const int n = int(t.members.size());
  MatrixXd A = rows_of(t, range);
  A(n - 1, t.pump.shaft) += eps_1 * t.D_1;
  A(n - 1, t.motor.shaft) -= eps_2 * t.D_2;
  std::vector<double> w(std::size_t(n), 0.0);
  w[std::size_t(n - 2)] = omega_e;
  if (eliminate(A, &w) == 0.0) return std::vector<double>(std::size_t(n), std::numeric_limits<double>::quiet_NaN());
  return w;
}

RangeStatics range_statics(const Topology& t, int range, double eps_1, double eps_2, double M_o) {
  const int n = int(t.members.size());
  MatrixXd A = rows_of(t, range);
  A(n - 1, t.pump.shaft) += eps_1 * t.D_1;
  A(n - 1, t.motor.shaft) -= eps_2 * t.D_2;
  std::vector<double> mu(std::size_t(n), 0.0);
  mu[std::size_t(t.output)] = M_o;  // Aᵀ·μ = −τ_ext: the load takes M_o off the output
  RangeStatics s{};
  if (eliminate(A.transpose(), &mu) == 0.0) {
    s.M_e = s.dp = std::numeric_limits<double>::quiet_NaN();
    return s;
  }
  s.multipliers = mu;
  s.M_e = mu[std::size_t(n - 2)];  // engine row: the torque the engine supplies
  s.dp = -mu[std::size_t(n - 1)];  // flow row: −Δp (units in m³/rad)
  return s;
}

LossyStatics range_statics_lossy(const Topology& t, int range, double omega_e, double eps_1, double eps_2, double M_o) {
  const int n = int(t.members.size());
  const std::vector<double> w = member_speeds(t, range, omega_e, eps_1, eps_2);
  const std::size_t np = t.planetaries.size(), ng = t.gears.size();
  std::vector<int> sign(np + ng, 1);
  LossyStatics out;
  out.element_loss.assign(np + ng, 0.0);
  std::vector<double> mu;
  for (int it = 0; it < 20; ++it) {
    out.iterations = it + 1;
    // Torque rows: the kinematic rows with the loss coefficients in place of i0 and k.
    MatrixXd B = rows_of(t, range);
    for (std::size_t k = 0; k < np; ++k) {
      const TopoPlanetary& p = t.planetaries[k];
      const double c = p.i0() * std::pow(p.eta0, sign[k]);
      B(int(k), p.sun) = 1.0;
      B(int(k), p.ring) = -c;
      B(int(k), p.carrier) = -(1.0 - c);
    }
    for (std::size_t k = 0; k < ng; ++k) {
      const TopoGear& g = t.gears[k];
      B(int(np + k), g.to) = 1.0;
      B(int(np + k), g.from) = -g.ratio / std::pow(g.eta, sign[np + k]);
    }
    B(n - 1, t.pump.shaft) += eps_1 * t.D_1;
    B(n - 1, t.motor.shaft) -= eps_2 * t.D_2;
    mu.assign(std::size_t(n), 0.0);
    mu[std::size_t(t.output)] = M_o;
    if (eliminate(B.transpose(), &mu) == 0.0) return out;
    // Element torques (into the element at each port) from its multiplier, and the signs. An
    // element that carries no power (an idle gear of another range) keeps its sign: round-off
    // would flip it back and forth.
    bool changed = false;
    const double idle = 1e-9 * std::abs(M_o * w[std::size_t(t.output)]) + 1e-300;
    const auto update = [&](std::size_t k, double P) {
      if (std::abs(P) <= idle) return;
      const int sg = P > 0 ? 1 : -1;
      changed = changed || sg != sign[k];
      sign[k] = sg;
    };
    for (std::size_t k = 0; k < np; ++k) {
      const TopoPlanetary& p = t.planetaries[k];
      const double c = p.i0() * std::pow(p.eta0, sign[k]);
      const double T_s = mu[k], T_r = -c * T_s, T_c = -(1.0 - c) * T_s;
      // The element's torques act on the members; into the set they are their negatives.
      update(k, -T_s * (w[std::size_t(p.sun)] - w[std::size_t(p.carrier)]));  // carrier-frame power into the set
      out.element_loss[k] = T_s * w[std::size_t(p.sun)] + T_r * w[std::size_t(p.ring)] + T_c * w[std::size_t(p.carrier)];
    }
    for (std::size_t k = 0; k < ng; ++k) {
      const TopoGear& g = t.gears[k];
      const double e = std::pow(g.eta, sign[np + k]);
      const double T_to = mu[np + k], T_from = -g.ratio / e * T_to;
      update(np + k, -T_from * w[std::size_t(g.from)]);  // power into the gear at its from side
      out.element_loss[np + k] = T_to * w[std::size_t(g.to)] + T_from * w[std::size_t(g.from)];
    }
    if (!changed) {
      out.converged = true;
      break;
    }
  }
  // The element's torques on the members deliver −loss: the loss is the power they take.
  out.loss = 0.0;
  for (double& l : out.element_loss) {
    l = -l;
    out.loss += l;
  }
  out.M_e = mu[std::size_t(n - 2)];
  out.dp = -mu[std::size_t(n - 1)];
  return out;
}

Settings settings_at(const Topology& t, double sigma) {
  const TopoUnit &p = t.pump, &m = t.motor;
  if (sigma <= 1.0) return {p.eps_min + sigma * (p.eps_max - p.eps_min), m.eps_max};
  return {p.eps_max, m.eps_max - (sigma - 1.0) * (m.eps_max - m.eps_min)};
}

RangeAnalysis analyse_ranges(const Topology& t) {
  RangeAnalysis out;
  std::vector<RangeKinematics> kin;
  const auto ab = [&](double sigma) {
    const Settings s = settings_at(t, sigma);
    return std::pair<double, double>{s.eps_1 * t.D_1, s.eps_2 * t.D_2};
  };
  // Linear function of (a, b) along the path at σ.
  const auto along = [&](double ca, double cb, double sigma) {
    const auto [a, b] = ab(sigma);
    return ca * a + cb * b;
  };
  // Zeros of c_a·a + c_b·b on the path (two segments).
  const auto zeros = [&](double ca, double cb) {
    std::vector<double> z;
    for (int seg = 0; seg < 2; ++seg) {
      double s;
      if (zero_on_segment(along(ca, cb, seg), along(ca, cb, seg + 1.0), s)) {
        const double sigma = seg + s;
        if (z.empty() || std::abs(z.back() - sigma) > 1e-12) z.push_back(sigma);
      }
    }
    return z;
  };
  for (std::size_t r = 0; r < t.ranges.size(); ++r) {
    const RangeKinematics k = range_kinematics(t, int(r));
    kin.push_back(k);
    RangeSummary s;
    s.name = t.ranges[r].name;
    for (int c : t.ranges[r].engaged) s.engaged.push_back(t.clutches[std::size_t(c)].name);
    const auto R = [&](double sigma) {
      const auto [a, b] = ab(sigma);
      return k.ratio(t.output, a, b);
    };
    s.bounded = zeros(k.den_a, k.den_b).empty();
    s.ratio_min = std::numeric_limits<double>::infinity();
    s.ratio_max = -s.ratio_min;
    if (s.bounded)
      for (double sigma : {0.0, 1.0, 2.0}) {
        s.ratio_min = std::min(s.ratio_min, R(sigma));
        s.ratio_max = std::max(s.ratio_max, R(sigma));
      }
    for (const TopoUnit* u : {&t.pump, &t.motor})
      for (double sigma : zeros(k.num_a[std::size_t(u->shaft)], k.num_b[std::size_t(u->shaft)])) {
        s.full_mechanical_ratios.push_back(R(sigma));
        s.full_mechanical_unit.push_back(u->name);
      }
    out.ranges.push_back(s);
  }
  for (std::size_t r = 0; r + 1 < t.ranges.size(); ++r) {
    const TopoRange &from = t.ranges[r], &to = t.ranges[r + 1];
    for (int c : to.engaged) {
      if (std::find(from.engaged.begin(), from.engaged.end(), c) != from.engaged.end()) continue;
      const TopoClutch& cl = t.clutches[std::size_t(c)];
      ShiftPoint sp;
      sp.from = from.name;
      sp.to = to.name;
      sp.clutch = cl.name;
      sp.ratio = std::numeric_limits<double>::quiet_NaN();
      const RangeKinematics& k = kin[r];
      const double ca = k.num_a[std::size_t(cl.a)] - (cl.b == kGround ? 0.0 : k.num_a[std::size_t(cl.b)]);
      const double cb = k.num_b[std::size_t(cl.a)] - (cl.b == kGround ? 0.0 : k.num_b[std::size_t(cl.b)]);
      const std::vector<double> z = zeros(ca, cb);
      if (!z.empty()) {
        const auto [a, b] = ab(z.front());
        sp.synchronous = true;
        sp.ratio = k.ratio(t.output, a, b);
        const Settings st = settings_at(t, z.front());
        sp.eps_1 = st.eps_1;
        sp.eps_2 = st.eps_2;
      }
      out.shifts.push_back(sp);
    }
  }
  return out;
}

}  // namespace hmt
