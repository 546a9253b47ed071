// The batch evaluator agrees with the scalar solve, for any length and thread count.
#include <catch2/catch.hpp>

#include "helpers.hpp"
#include "hmt/batch.hpp"
#include "hmt/options.hpp"

using namespace hmt;
using namespace hmt::test;

namespace {

ForwardBatch random_forward(Rng& r, Eigen::Index n, Load load) {
  ForwardBatch b;
  b.load = load;
  b.omega_e.resize(n);
  b.eps_1.resize(n);
  b.eps_2.resize(n);
  b.target.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double s = r.uniform(-0.9, 1.9);
    b.omega_e[i] = r.uniform(100, 250);
    b.eps_1[i] = schedule_eps_1(s);
    b.eps_2[i] = schedule_eps_2(s);
    b.target[i] = r.uniform(-800, 800);
  }
  if (n > 3) b.eps_1[3] = 0.0;  // output coupled: engine torque at ε_1 = 0 is singular, an unsolved point among them
  return b;
}

// An output-torque inverse batch of n points, its columns sized (to be filled).
InverseBatch inverse_batch(Eigen::Index n) {
  InverseBatch b;
  b.load = Load::output_torque;
  b.omega_e.resize(n);
  b.omega_o.resize(n);
  b.target.resize(n);
  return b;
}

// n output-torque inverse points within ±5 % of lockup ratio `lock` (half of them past it).
InverseBatch near_lockup(Rng& r, Eigen::Index n, double lock) {
  InverseBatch b = inverse_batch(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    b.omega_e[i] = r.uniform(1400, 2200) * units::rpm;
    b.omega_o[i] = r.uniform(0.95, 1.05) * lock * b.omega_e[i];
    b.target[i] = r.uniform(100, 900);
  }
  return b;
}

void require_same(const PointTable& a, const PointTable& b, double tol) {
  for_each_field(
      [&](const char* name, const Eigen::ArrayXd& x, const Eigen::ArrayXd& y) {
        REQUIRE(x.size() == y.size());
        for (Eigen::Index i = 0; i < x.size(); ++i) {
          INFO("field " << name << " row " << i);
          if (std::string(name) == "iterations") {
            CHECK(std::abs(x[i] - y[i]) <= (tol > 0 ? 1.0 : 0.0));  // a lane may need one more step
          } else if (std::isnan(x[i]) || std::isnan(y[i])) {
            CHECK((std::isnan(x[i]) && std::isnan(y[i])));
          } else {
            CHECK(std::abs(x[i] - y[i]) <= tol * std::max(1.0, std::max(std::abs(x[i]), std::abs(y[i]))));
          }
        }
      },
      a, b);
}

// The same for large tables, one assertion per field (an assertion per row is slow under the
// sanitizers): the worst relative difference, and rows with a number in one table only.
void require_same_columns(const PointTable& a, const PointTable& b, double tol) {
  for_each_field(
      [&](const char* name, const Eigen::ArrayXd& x, const Eigen::ArrayXd& y) {
        INFO("field " << name);
        REQUIRE(x.size() == y.size());
        double worst = 0;
        Eigen::Index nan_mismatch = 0;
        for (Eigen::Index i = 0; i < x.size(); ++i) {
          if (std::isnan(x[i]) || std::isnan(y[i])) nan_mismatch += std::isnan(x[i]) != std::isnan(y[i]);
          else worst = std::max(worst, std::abs(x[i] - y[i]) / std::max(1.0, std::max(std::abs(x[i]), std::abs(y[i]))));
        }
        CHECK(nan_mismatch == 0);
        INFO("worst relative difference " << worst);
        CHECK(worst <= (std::string(name) == "iterations" ? 1.0 : tol));
      },
      a, b);
}

}  // namespace

TEST_CASE("Batch forward evaluation equals the scalar loop to round-off", "[batch]") {
  const bool oc = GENERATE(true, false);
  const LossKind kind = GENERATE(LossKind::constant, LossKind::pourmovahed);
  const Eigen::Index n = GENERATE(1, 7, 8, 9, 1001);
  Rng r(400 + n + 2 * oc + int(kind));
  const Transmission<double> t = random_transmission(r, oc, kind, true);
  const ForwardBatch in = random_forward(r, n, Load::engine_torque);
  PointTable batch, scalar;
  evaluate(t, in, batch);
  evaluate_scalar(t, in, scalar);
  // Iteration counts agree exactly; values to round-off (FMA contraction may differ per lane).
  require_same(batch, scalar, 1e-9);
  if (n > 3 && oc) CHECK((int(batch.status[3]) & status::singular));
}

TEST_CASE("Batch inverse evaluation equals the scalar loop to round-off", "[batch]") {
  const bool oc = GENERATE(true, false);
  Rng r(500 + oc);
  const Transmission<double> t = random_transmission(r, oc, LossKind::pourmovahed, true);
  const Eigen::Index n = 515;
  InverseBatch in;
  in.load = Load::output_torque;
  in.omega_e = Eigen::ArrayXd::Constant(n, 2000 * units::rpm);
  in.omega_o = Eigen::ArrayXd::LinSpaced(n, 5.0, 180.0);
  in.target = Eigen::ArrayXd::LinSpaced(n, 900.0, 150.0);
  PointTable batch, scalar;
  evaluate(t, in, batch);
  evaluate_scalar(t, in, scalar);
  require_same(batch, scalar, 1e-9);
}

TEST_CASE("A design's points in lanes (solve_inverse_points_in_lanes, solve_inverse_guesses) equal the scalar solves", "[batch]") {
  const bool oc = GENERATE(true, false);
  // Every remainder of a packet: lanes from six points (five or fewer go one by one).
  const std::size_t n = GENERATE(1, 5, 6, 7, 8, 13, 14, 21);
  Rng r(530 + n + 100 * oc);
  const Transmission<double> t = random_transmission(r, oc, LossKind::pourmovahed, true);
  std::vector<double> w_e(n), w_o(n), M_o(n);
  for (std::size_t j = 0; j < n; ++j) {
    w_e[j] = r.uniform(1500, 2200) * units::rpm;
    w_o[j] = r.uniform(0.05, 0.9) * w_e[j];
    M_o[j] = r.uniform(-600, 900);
  }
  if (n > 4) M_o[4] = 1e7;  // beyond what the design carries: an unsolved point among solved ones
  std::vector<OperatingPoint<double>> lanes(n), scalar(n);
  solve_inverse_points_in_lanes(t, n, w_e.data(), w_o.data(), Load::output_torque, M_o.data(), lanes.data());
  solve_inverse_points(t, n, w_e.data(), w_o.data(), Load::output_torque, M_o.data(), scalar.data());
  std::vector<double> s(n), dp(n);
  const bool all = solve_inverse_guesses(t, n, w_e.data(), w_o.data(), Load::output_torque, M_o.data(), s.data(), dp.data());
  bool every = true;
  for (std::size_t j = 0; j < n; ++j) {
    INFO("point " << j << " of " << n);
    const bool solved = !(int(scalar[j].status) & status::unsolved);
    every = every && solved;
    CHECK(lanes[j].status == scalar[j].status);
    for_each_field(
        [&](const char* name, double x, double y) {
          INFO("field " << name);
          if (std::string(name) == "iterations") CHECK(std::abs(x - y) <= 1.0);
          else if (std::isnan(x) || std::isnan(y)) CHECK((std::isnan(x) && std::isnan(y)));
          else CHECK(std::abs(x - y) <= 1e-9 * std::max(1.0, std::max(std::abs(x), std::abs(y))));
        },
        lanes[j], scalar[j]);
    if (solved) {
      CHECK(std::abs(s[j] - scalar[j].s) <= 1e-9);
      CHECK(std::abs(dp[j] - scalar[j].dp) <= 1e-9 * std::max(1.0, std::abs(scalar[j].dp)));
    }
  }
  CHECK(all == every);
  if (n > 4) CHECK(!all);
}

TEST_CASE("A batch beyond the caches (streamed stores) equals the scalar loop", "[batch]") {
  Rng r(450);
  const Transmission<double> t = random_transmission(r, true, LossKind::pourmovahed, true);
  // 40 001 points × 32 columns = 10 MB: past the size at which the table is streamed.
  const ForwardBatch in = random_forward(r, 40001, Load::output_torque);
  PointTable batch, scalar;
  evaluate(t, in, batch);
  evaluate_scalar(t, in, scalar);
  require_same_columns(batch, scalar, 1e-9);
}

TEST_CASE("Batch results do not depend on the thread count", "[batch][threads]") {
  Rng r(600);
  const Transmission<double> t = random_transmission(r, true, LossKind::pourmovahed, true);
  const ForwardBatch in = random_forward(r, 50001, Load::output_torque);
  PointTable one, two, all;
  BatchOptions o;
  o.min_per_thread = 1000;
  o.threads = 1;
  evaluate(t, in, one, o);
  o.threads = 2;
  evaluate(t, in, two, o);
  o.threads = 0;
  evaluate(t, in, all, o);
  require_same(one, two, 0.0);
  require_same(one, all, 0.0);
}

TEST_CASE("Batch inputs of unequal length are refused", "[batch]") {
  Rng r(700);
  const Transmission<double> t = random_transmission(r, true, LossKind::lossless, false);
  ForwardBatch in = random_forward(r, 10, Load::output_torque);
  in.eps_2.resize(9);
  PointTable out;
  CHECK_THROWS_WITH(evaluate(t, in, out), Catch::Contains("eps_2") && Catch::Contains("9 rows"));
}

TEST_CASE("A batch of designs equals scalar solves of each design", "[batch][designs]") {
  const bool oc = GENERATE(true, false);
  Rng r(800 + oc);
  const Transmission<double> base = random_transmission(r, oc, LossKind::pourmovahed, true);
  const Eigen::Index n = 203;
  DesignBatch d;
  for (auto* a : {&d.k_p, &d.k_2, &d.k_hm, &d.D_1, &d.D_2}) a->resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    d.k_p[i] = r.uniform(0.7, 1.4);
    d.k_2[i] = oc ? r.uniform(0.7, 1.6) : r.uniform(0.3, 0.7);
    d.k_hm[i] = r.uniform(0.5, 1.5);
    d.D_1[i] = r.uniform(50, 150) * units::cm3_per_rev;
    d.D_2[i] = r.uniform(80, 250) * units::cm3_per_rev;
  }
  const ForwardBatch in = random_forward(r, n, Load::engine_torque);
  PointTable out;
  evaluate_designs(base, d, in, out);
  PointTable ref;
  resize(ref, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    Transmission<double> t = base;
    std::visit(
        [&](auto& c) {
          using C = std::decay_t<decltype(c)>;
          if constexpr (std::is_same_v<C, OutputCoupled<double>>) c = OutputCoupled<double>{d.k_p[i], d.k_2[i], d.k_hm[i], c.eta};
          else c = InputCoupled<double>{d.k_p[i], d.k_2[i], d.k_hm[i], c.eta};
        },
        t.circuit);
    t.unit_1.displacement = d.D_1[i];
    t.unit_2.displacement = d.D_2[i];
    const OperatingPoint<double> p = solve_forward(t, in.omega_e[i], in.eps_1[i], in.eps_2[i], in.load, in.target[i]);
    for_each_field([&](const char*, Eigen::ArrayXd& col, const double& v) { col[i] = v; }, ref, p);
  }
  require_same(out, ref, 1e-9);
}

TEST_CASE("The inverse batch near lockup, its slow lanes resumed together, equals the scalar loop", "[batch]") {
  Rng r(610);
  const Transmission<double> t = random_transmission(r, true, LossKind::pourmovahed, true);
  const OutputCoupled<double>& oc = std::get<OutputCoupled<double>>(t.circuit);
  const double lock = lockup_ratio(oc);
  REQUIRE(lock > 0);
  // 1001 points (a tail packet), and 32 003 (streamed: packets with queued lanes staged until those are done).
  for (const Eigen::Index n : {Eigen::Index(1001), Eigen::Index(32003)}) {
    const InverseBatch in = near_lockup(r, n, lock);
    // A solve stopped after 3 iterations and resumed from the 4th ends bit for bit where the
    // whole one does (the batch resumes its slow lanes so), with many points resumed. Just
    // past lockup Newton from the lossless guess leaves the schedule (ε_2 < 0) and is
    // reflected back into it (ScheduleReflection); every solution lies inside (|s| ≤ 2),
    // and on both sides of lockup. (Half the points ask for more torque than this small
    // transmission's losses leave near lockup, and have no solution.)
    int resumed = 0, differ = 0, reflected = 0, outside = 0, unsolved = 0;
    with_kernel(t, SolverOptions{}, [&](const auto& k) {
      using K = std::decay_t<decltype(k)>;
      for (Eigen::Index i = 0; i < n; ++i) {
        const auto whole = k.inverse_solution(in.omega_e[i], in.omega_o[i], in.load, in.target[i]);
        auto parts = k.inverse_begin(in.omega_e[i], in.omega_o[i], in.load, in.target[i], 3);
        if (K::pending(parts)) {
          ++resumed;
          k.inverse_resume(in.omega_e[i], in.omega_o[i], in.load, in.target[i], 4, parts);
        }
        const auto same = [](double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); };
        differ += !(same(parts.x, whole.x) && same(parts.p, whole.p) && parts.iterations == whole.iterations &&
                    parts.converged == whole.converged);
        if (!whole.converged) {
          ++unsolved;
          continue;
        }
        outside += std::abs(whole.x) > 2;
        // Lossless guess on one branch, the solution on the other.
        const UnitSpeeds<double> w = unit_speeds(oc, in.omega_e[i], in.omega_o[i]);
        const double s0 = schedule_of_ratio(t.unit_2.displacement * w.omega_2 / (t.unit_1.displacement * w.omega_1));
        reflected += s0 * whole.x < 0;
      }
      return 0;
    });
    INFO(n << " points, " << resumed << " resumed after 3 iterations, " << reflected << " reflected, " << outside
           << " outside the schedule, " << unsolved << " unsolved");
    CHECK(resumed > n / 4);
    CHECK(differ == 0);
    CHECK(outside == 0);
    CHECK(reflected > n / 10);
    PointTable scalar;
    evaluate_scalar(t, in, scalar);
    for (const int threads : {1, 2}) {
      BatchOptions o;
      o.threads = threads;
      o.min_per_thread = 100;
      PointTable batch;
      evaluate(t, in, batch, o);
      require_same_columns(batch, scalar, 1e-9);
    }
  }
}

TEST_CASE("A batch streamed in chunks through a sink gives the numbers of evaluate and every point once", "[batch][threads]") {
  Rng r(900);
  const Transmission<double> t = random_transmission(r, true, LossKind::pourmovahed, true);
  const Eigen::Index n = 10007;  // not a multiple of any chunk below
  const ForwardBatch fwd = random_forward(r, n, Load::output_torque);
  InverseBatch inv;
  inv.load = Load::output_torque;
  inv.omega_e = Eigen::ArrayXd::Constant(n, 2000 * units::rpm);
  inv.omega_o = Eigen::ArrayXd::LinSpaced(n, 5.0, 180.0);
  inv.target = Eigen::ArrayXd::LinSpaced(n, 900.0, 150.0);
  const ForwardView fv{fwd.load, n, fwd.omega_e.data(), fwd.eps_1.data(), fwd.eps_2.data(), fwd.target.data()};
  const InverseView iv{inv.load, n, inv.omega_e.data(), inv.omega_o.data(), inv.target.data()};
  PointTable whole_f, whole_i;
  evaluate(t, fwd, whole_f);
  evaluate(t, inv, whole_i);
  const Eigen::Index chunk = GENERATE(Eigen::Index(1), Eigen::Index(kLanes), Eigen::Index(64), Eigen::Index(4096));
  const int threads = GENERATE(1, 2);
  INFO("chunk " << chunk << ", " << threads << " threads");
  BatchOptions o;
  o.threads = threads;
  o.min_per_thread = 1000;
  for (const bool inverse : {false, true}) {
    INFO((inverse ? "inverse" : "forward"));
    // The sink writes the rows it is given into a whole table (distinct rows: safe across
    // threads) and counts the visits of each point.
    PointTable assembled;
    resize(assembled, n);
    std::vector<int> visits(std::size_t(n), 0);
    std::atomic<bool> oversized{false};  // (no Catch assertion inside the sink: it runs on the workers)
    const ChunkSink sink = [&](const PointTable& part, Eigen::Index first, Eigen::Index count) {
      if (count > chunk) oversized = true;
      for_each_field([&](const char*, Eigen::ArrayXd& to, const Eigen::ArrayXd& from) { to.segment(first, count) = from.head(count); },
                     assembled, part);
      for (Eigen::Index i = first; i < first + count; ++i) ++visits[std::size_t(i)];
    };
    const bool ran = inverse ? evaluate_chunked(t, iv, sink, o, chunk) : evaluate_chunked(t, fv, sink, o, chunk);
    REQUIRE(ran);
    CHECK_FALSE(oversized.load());
    CHECK(std::all_of(visits.begin(), visits.end(), [](int v) { return v == 1; }));
    require_same_columns(assembled, inverse ? whole_i : whole_f, 0.0);
  }
  // An empty chunk, or no sink, is refused; a set cancel flag stops it.
  CHECK_THROWS_AS(evaluate_chunked(t, fv, [](const PointTable&, Eigen::Index, Eigen::Index) {}, o, 0), OptionError);
  CHECK_THROWS_AS(evaluate_chunked(t, fv, ChunkSink{}, o), std::invalid_argument);
  std::atomic<bool> stop{true};
  o.cancel = &stop;
  CHECK_FALSE(evaluate_chunked(t, fv, [](const PointTable&, Eigen::Index, Eigen::Index) {}, o));
}

TEST_CASE("Every kernel this machine runs gives the numbers of the SSE2 kernel on every circuit and loss model", "[batch][kernel]") {
  // 10^5 random points per circuit and loss model, forward and inverse (near lockup among
  // them), on each instruction set: bit for bit the SSE2 kernel's, and the scalar loop's on
  // the first points (no kernel contracts multiply-adds, and a lane does what the double does).
  const KernelGuard guard;
  const std::vector<std::string> isas = kernel::available();
  REQUIRE(!isas.empty());  // the built-in kernel first: SSE2 ("native" in a native build)
  const Eigen::Index n = kSanitized ? 4000 : 100000;
  for (const bool oc : {true, false})
    for (const LossKind kind : {LossKind::lossless, LossKind::constant, LossKind::pourmovahed, LossKind::schloesser,
                                LossKind::mccandlish_dorey, LossKind::polynomial}) {
      Rng r(7000 + 10 * int(kind) + oc);
      const Transmission<double> t = random_transmission(r, oc, kind, true);
      const ForwardBatch fwd = random_forward(r, n, Load::output_torque);
      InverseBatch inv = inverse_batch(n);
      for (Eigen::Index i = 0; i < n; ++i) {
        inv.omega_e[i] = r.uniform(100, 250);
        inv.omega_o[i] = r.uniform(2.0, 200.0);
        inv.target[i] = r.uniform(-900, 900);
      }
      const Eigen::Index m = 2000;  // the scalar loop on the first points
      ForwardBatch fwd_m{fwd.load, fwd.omega_e.head(m), fwd.eps_1.head(m), fwd.eps_2.head(m), fwd.target.head(m)};
      InverseBatch inv_m{inv.load, inv.omega_e.head(m), inv.omega_o.head(m), inv.target.head(m)};
      PointTable scalar_f, scalar_i, sse2_f, sse2_i;
      evaluate_scalar(t, fwd_m, scalar_f);
      evaluate_scalar(t, inv_m, scalar_i);
      for (const std::string& isa : isas) {
        INFO("kernel " << isa << (oc ? ", output" : ", input") << " coupled, loss model " << int(kind));
        kernel::select(isa);
        REQUIRE(kernel::name() == isa);
        PointTable f, i, f_m, i_m;
        evaluate(t, fwd, f);
        evaluate(t, inv, i);
        if (isa == isas.front()) {
          sse2_f = f;
          sse2_i = i;
        }
        require_same_columns(f, sse2_f, 0.0);
        require_same_columns(i, sse2_i, 0.0);
        evaluate(t, fwd_m, f_m);
        evaluate(t, inv_m, i_m);
        require_same_columns(f_m, scalar_f, 0.0);
        require_same_columns(i_m, scalar_i, 0.0);
      }
    }
  // A kernel this CPU or build lacks is refused by name.
  CHECK_THROWS_WITH(kernel::select("avx9"), Catch::Contains("avx9"));
}

TEST_CASE("A batch writes only the columns asked for and their numbers are those of the whole table", "[batch]") {
  Rng r(950);
  const Transmission<double> t = random_transmission(r, true, LossKind::pourmovahed, true);
  const Eigen::Index n = 5003;
  const ForwardBatch fwd = random_forward(r, n, Load::output_torque);
  PointTable whole, some, chunked;
  evaluate(t, fwd, whole);
  BatchOptions o;
  o.columns = Columns::of({"eta", "P_loss", "status", "dp"});
  CHECK(o.columns.count() == 4);
  evaluate(t, fwd, some, o);
  CHECK(some.eta.size() == n);
  CHECK(some.P_loss.size() == n);
  CHECK(some.M_e.size() == 0);
  CHECK(some.iterations.size() == 0);
  for (Eigen::Index i = 0; i < n; ++i) {
    INFO("row " << i);
    for (const auto& [a, b] : {std::pair{some.eta[i], whole.eta[i]}, {some.P_loss[i], whole.P_loss[i]}, {some.dp[i], whole.dp[i]},
                               {some.status[i], whole.status[i]}})
      CHECK(((std::isnan(a) && std::isnan(b)) || a == b));
  }
  // Chunked: the sink's table holds the same columns alone.
  resize(chunked, n, o.columns);
  std::atomic<bool> extra{false};
  const ForwardView fv{fwd.load, n, fwd.omega_e.data(), fwd.eps_1.data(), fwd.eps_2.data(), fwd.target.data()};
  REQUIRE(evaluate_chunked(t, fv, [&](const PointTable& part, Eigen::Index first, Eigen::Index count) {
    if (part.M_e.size() != 0) extra = true;
    chunked.eta.segment(first, count) = part.eta.head(count);
  }, o, 512));
  CHECK_FALSE(extra.load());
  CHECK((chunked.eta == some.eta || (chunked.eta.isNaN() && some.eta.isNaN())).all());
  // The inverse near lockup too, in cache and beyond it (streamed), where the slow lanes are
  // queued, resumed and written again.
  const double lock = lockup_ratio(std::get<OutputCoupled<double>>(t.circuit));
  for (const Eigen::Index m : {Eigen::Index(3001), Eigen::Index(40003)}) {
    const InverseBatch inv = near_lockup(r, m, lock);
    PointTable all_i, some_i;
    evaluate(t, inv, all_i);
    evaluate(t, inv, some_i, o);
    CHECK(some_i.s.size() == 0);
    double worst = 0;
    Eigen::Index mismatched = 0;
    for (Eigen::Index i = 0; i < m; ++i) {
      if (std::isnan(all_i.eta[i]) || std::isnan(some_i.eta[i])) mismatched += std::isnan(all_i.eta[i]) != std::isnan(some_i.eta[i]);
      else worst = std::max(worst, std::abs(all_i.eta[i] - some_i.eta[i]));
      mismatched += all_i.status[i] != some_i.status[i];
    }
    CHECK(mismatched == 0);
    CHECK(worst == 0.0);
  }
  // An unknown field or none at all is refused by name.
  CHECK_THROWS_WITH(Columns::of({"eta", "effciency"}), Catch::Contains("effciency"));
  o.columns = Columns::of(std::vector<std::string>{});
  CHECK_THROWS_AS(evaluate(t, fwd, some, o), OptionError);
}
