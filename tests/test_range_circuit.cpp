// A range of a generic layout as a circuit of the steady-state kernel (range_circuit.hpp):
// one-range layouts of today's circuits give today's forward and inverse solves with unit and
// gear losses; on the shipped multi-range layouts every solved point balances power with the
// elements' own losses, circulating power included.
#include <catch2/catch.hpp>

#include <random>

#include <ceres/jet.h>

#include "helpers.hpp"
#include "hmt/io/topology_problem.hpp"
#include "hmt/range_circuit.hpp"
#include "hmt/steady_state.hpp"
#include "hmt/units.hpp"

using namespace hmt;

namespace {

// Both solves of a kernel at one point: forward at (ε_1, ε_2) with output torque M_o, inverse
// at the forward point's output speed with the same torque.
template <class K> std::pair<OperatingPoint<double>, OperatingPoint<double>> both(const K& k, double w_e, double e1, double e2, double M_o) {
  const OperatingPoint<double> f = k.forward(w_e, e1, e2, Load::output_torque, M_o);
  const OperatingPoint<double> i = k.inverse(w_e, f.omega_o, Load::output_torque, M_o);
  return {f, i};
}

void check_same(const OperatingPoint<double>& a, const OperatingPoint<double>& b) {
  REQUIRE(int(a.status) == int(b.status));
  const auto near = [](double x, double y, double scale) { return std::abs(x - y) <= 1e-9 * scale; };
  const double P = std::abs(a.P_in) + 1.0;
  CHECK(near(a.omega_o, b.omega_o, std::abs(a.omega_e)));
  CHECK(near(a.omega_1, b.omega_1, std::abs(a.omega_e)));
  CHECK(near(a.omega_2, b.omega_2, std::abs(a.omega_e)));
  CHECK(near(a.dp, b.dp, std::abs(a.dp) + 1e3));
  CHECK(near(a.M_e, b.M_e, std::abs(a.M_e) + 1.0));
  CHECK(near(a.eps_1, b.eps_1, 1.0));
  CHECK(near(a.eps_2, b.eps_2, 1.0));
  CHECK(near(a.P_loss, b.P_loss, P));
  CHECK(near(a.L_gear_1 + a.L_gear_2 + a.L_mech, b.L_gear_1 + b.L_gear_2 + b.L_mech, P));
  CHECK(near(a.P_h_ratio_ideal, b.P_h_ratio_ideal, 1.0));
}

}  // namespace

TEST_CASE("A one-range layout through the kernel equals the k-form with unit and gear losses", "[topology][range_circuit]") {
  const LossModel<double> loss = Pourmovahed<double>{4.26e-9, 0, 23.5e3, 53.7e-3, 53.6};
  std::mt19937_64 g(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int solved = 0;
  for (int oc = 0; oc < 2; ++oc)
    for (int trial = 0; trial < 12; ++trial) {
      Transmission<double> t = test::thesis_transmission(oc == 1, loss);
      const GearEfficiencies<double> eta{0.96 + 0.03 * u(g), 0.95 + 0.04 * u(g), 0.97 + 0.02 * u(g)};
      Topology topo;
      RangeCircuit<double> rc;
      std::visit(
          [&](auto& c) {
            c.eta = eta;
            topo = one_range_topology(c, t.unit_1.displacement, t.unit_2.displacement);
          },
          t.circuit);
      rc = range_circuit(topo, 0);
      const double w_e = 2000 * units::rpm;
      // Settings across the schedule, loads driving and braking.
      const double e1 = oc ? 0.15 + 0.85 * u(g) : 0.2 + 0.8 * u(g), e2 = 0.35 + 0.65 * u(g);
      const double M_o = (trial % 3 == 2 ? -1.0 : 1.0) * (300 + 1500 * u(g));
      INFO((oc ? "output" : "input") << " coupled, trial " << trial << ", eps " << e1 << " " << e2 << ", M_o " << M_o);
      const auto ref = with_kernel(t, SolverOptions{}, [&](const auto& k) { return both(k, w_e, e1, e2, M_o); });
      const auto got = with_circuit_kernel(rc, t.unit_1, t.unit_2, t.fluid, t.limits, SolverOptions{},
                                           [&](const auto& k) { return both(k, w_e, e1, e2, M_o); });
      if (int(ref.first.status) & status::unsolved) continue;  // e.g. a load beyond what the losses allow
      ++solved;
      check_same(ref.first, got.first);
      check_same(ref.second, got.second);
    }
  CHECK(solved >= 18);
}

TEST_CASE("Every range of the shipped layouts balances power with unit and mesh losses", "[topology][range_circuit][losses]") {
  for (const char* name : {"tractor_two_range_topology", "compound_two_range_topology", "mathworks_cvt_4range_topology"}) {
    const io::TopologyProblem p = io::load_topology_problem(std::string(HMT_SOURCE_DIR) + "/problems/" + name + ".toml");
    const Topology& t = p.topology;
    const Fluid<double> fluid{0.0278, 870, 1.5e9};
    int solved = 0;
    std::size_t lossy_elements = 0;  // a range without lossy gears in its path has none
    for (std::size_t r = 0; r < t.ranges.size(); ++r) {
      const RangeCircuit<double> rc = range_circuit(t, int(r));
      lossy_elements += rc.table->elements.size();
      for (double e1 : {-0.8, -0.3, 0.2, 0.6, 1.0})
        for (double M_o : {-600.0, 400.0, 1500.0}) {
          const Settings st{std::clamp(e1, t.pump.eps_min, t.pump.eps_max), t.motor.eps_max};
          const OperatingPoint<double> op = with_circuit_kernel(rc, p.pump, p.motor, fluid, Limits<double>{}, SolverOptions{}, [&](const auto& k) {
            return k.forward(p.omega_e, st.eps_1, st.eps_2, Load::output_torque, M_o);
          });
          if (int(op.status) & status::unsolved) continue;
          ++solved;
          INFO(name << " range " << t.ranges[r].name << ", eps_1 " << st.eps_1 << ", M_o " << M_o);
          // The elements' losses add up to the mechanical balance, and input = output + losses.
          const double mech = op.P_in + op.M_2 * op.omega_2 - op.M_1 * op.omega_1 - op.P_out;
          CHECK(std::abs(mech - op.L_mech) <= 1e-9 * (std::abs(op.P_in) + 1.0));
          CHECK(op.L_mech >= -1e-9 * (std::abs(op.P_in) + 1.0));
          CHECK(std::abs(op.P_in - op.P_out - op.P_loss) <= 1e-9 * (std::abs(op.P_in) + 1.0));
          const std::vector<double> el = range_element_losses(rc, op.M_1, op.M_2, op.omega_e, op.omega_o);
          double sum = 0;
          for (double l : el) {
            CHECK(l >= -1e-9 * (std::abs(op.P_in) + 1.0));
            sum += l;
          }
          CHECK(std::abs(sum - op.L_mech) <= 1e-9 * (std::abs(op.P_in) + 1.0));
        }
    }
    CHECK(solved > 10);
    CHECK(lossy_elements > 0);
  }
}

TEST_CASE("Range-circuit solves are Jet-capable: derivatives of the inverse solve equal central differences", "[topology][range_circuit][jet]") {
  using J = ceres::Jet<double, 2>;
  const io::TopologyProblem p = io::load_topology_problem(std::string(HMT_SOURCE_DIR) + "/problems/mathworks_cvt_4range_topology.toml");
  const Fluid<double> fluid{0.0278, 870, 1.5e9};
  for (int r = 0; r < 4; ++r) {
    const RangeCircuit<double> rc = range_circuit(p.topology, r);
    const RangeKinematics k = range_kinematics(p.topology, r);
    // A speed inside the range: its full-mechanical point plus a little.
    const double a = 0.3 * p.topology.D_1, b = p.topology.D_2;
    const double w_o0 = k.ratio(p.topology.output, a, b) * p.omega_e, M_o0 = 700.0;
    const auto solve = [&](const auto& w_o, const auto& M_o) {
      using T = std::decay_t<decltype(w_o)>;
      return with_circuit_kernel(rc, p.pump, p.motor, fluid, Limits<double>{}, SolverOptions{},
                                 [&](const auto& kern) { return kern.inverse(T(p.omega_e), w_o, Load::output_torque, M_o); });
    };
    const OperatingPoint<J> j = solve(J(w_o0, 0), J(M_o0, 1));
    REQUIRE(int(j.status.a) == status::ok);
    const double h_w = 1e-6 * w_o0, h_m = 1e-6 * M_o0;
    const auto fd = [&](double dw, double dm) {
      const OperatingPoint<double> plus = solve(w_o0 + dw, M_o0 + dm), minus = solve(w_o0 - dw, M_o0 - dm);
      return std::pair<double, double>{(plus.eps_1 - minus.eps_1) / (2 * (dw + dm)), (plus.M_e - minus.M_e) / (2 * (dw + dm))};
    };
    const auto [de_dw, dM_dw] = fd(h_w, 0.0);
    const auto [de_dm, dM_dm] = fd(0.0, h_m);
    INFO("range " << r + 1);
    CHECK(std::abs(j.eps_1.v[0] - de_dw) <= 1e-5 * (std::abs(de_dw) + 1e-6));
    CHECK(std::abs(j.eps_1.v[1] - de_dm) <= 1e-5 * (std::abs(de_dm) + 1e-9));
    CHECK(std::abs(j.M_e.v[0] - dM_dw) <= 1e-5 * (std::abs(dM_dw) + 1e-6));
    CHECK(std::abs(j.M_e.v[1] - dM_dm) <= 1e-5 * (std::abs(dM_dm) + 1e-6));
  }
}
