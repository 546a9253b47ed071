#include "hmt/batch.hpp"
#include "hmt/detail/kernel_table.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>

#include <immintrin.h>

#include "hmt/parallel.hpp"

namespace hmt {
namespace {

using Eigen::Index;

// Lanes i..i+m of a column; a short tail repeats its last point so that every lane holds a valid input.
inline Lanes load_lanes(const double* a, Index i, Index m) {
  if (m == kLanes) return Lanes::load(a + i);
  Lanes x;
  for (Index j = 0; j < kLanes; ++j) x.set(int(j), a[i + std::min(j, m - 1)]);
  return x;
}
inline Lanes load_lanes(const Eigen::ArrayXd& a, Index i, Index m) { return load_lanes(a.data(), i, m); }

// A lane packet written past the caches (one non-temporal store of the lanes' width). A table
// larger than the caches is otherwise read from memory before it is written (read for
// ownership), doubling the traffic of a batch whose 32 output columns outweigh its inputs.
// Columns not aligned to the width store normally.
#if defined(__AVX512F__)
using Wide = __m512d;
HMT_INLINE void stream_wide(double* p, Wide x) { _mm512_stream_pd(p, x); }
#elif defined(__AVX__)
using Wide = __m256d;
HMT_INLINE void stream_wide(double* p, Wide x) { _mm256_stream_pd(p, x); }
#else
using Wide = __m128d;
HMT_INLINE void stream_wide(double* p, Wide x) { _mm_stream_pd(p, x); }
#endif
static_assert(sizeof(Wide) == sizeof(Lanes::raw), "one store per packet: the lanes are the widest vector (num.hpp)");

HMT_INLINE void stream(double* p, const Lanes& v) {
  if (reinterpret_cast<std::uintptr_t>(p) % sizeof(Wide) != 0) {
    v.store(p);
    return;
  }
  Wide x;
  __builtin_memcpy(&x, &v.v, sizeof x);
  stream_wide(p, x);
}

// Tables beyond this size are streamed [bytes].
constexpr double kStreamBytes = 8e6;

// (A column left empty is one the caller did not ask for: BatchOptions::columns.)
template <bool Stream> inline void store_lanes(PointTable& out, const OperatingPoint<Lanes>& op, Index i, Index m) {
  for_each_field(
      [&](const char*, Eigen::ArrayXd& col, const Lanes& v) {
        if (col.size() == 0) return;
        if (m == kLanes) {
          if constexpr (Stream) stream(col.data() + i, v);
          else v.store(col.data() + i);
        } else {
          for (Index j = 0; j < m; ++j) col[i + j] = v[int(j)];
        }
      },
      out, op);
}

// Bytes of a table of n points.
double table_bytes(Index n, const Columns& columns) { return double(n) * columns.count() * sizeof(double); }

inline void store_scalar(PointTable& out, const OperatingPoint<double>& op, Index i) {
  for_each_field([&](const char*, Eigen::ArrayXd& col, const double& v) { col[i] = v; }, out, op);
}

void require_length(const Eigen::ArrayXd& a, Index n, const char* name) {
  if (a.size() != n)
    throw std::invalid_argument(std::string("batch input '") + name + "' has " + std::to_string(a.size()) +
                                " rows, expected " + std::to_string(n));
}

ForwardView view_of(const ForwardBatch& in) {
  const Index n = in.omega_e.size();
  require_length(in.eps_1, n, "eps_1");
  require_length(in.eps_2, n, "eps_2");
  require_length(in.target, n, "target");
  return {in.load, n, in.omega_e.data(), in.eps_1.data(), in.eps_2.data(), in.target.data()};
}

InverseView view_of(const InverseBatch& in) {
  const Index n = in.omega_e.size();
  require_length(in.omega_o, n, "omega_o");
  require_length(in.target, n, "target");
  return {in.load, n, in.omega_e.data(), in.omega_o.data(), in.target.data()};
}

void check(const ForwardView& in) {
  if (in.n < 0 || (in.n > 0 && !(in.omega_e && in.eps_1 && in.eps_2 && in.target)))
    throw std::invalid_argument("forward batch: a view needs n ≥ 0 and every input column");
}

void check(const InverseView& in) {
  if (in.n < 0 || (in.n > 0 && !(in.omega_e && in.omega_o && in.target)))
    throw std::invalid_argument("inverse batch: a view needs n ≥ 0 and every input column");
  if (in.load == Load::output_speed)
    throw std::invalid_argument("inverse batch: the output speed is given; load must be output_torque or engine_torque");
}

template <class K> OperatingPoint<Lanes> solve_lanes(const K& k, const ForwardView& in, Index i, Index m) {
  return k.forward(load_lanes(in.omega_e, i, m), load_lanes(in.eps_1, i, m), load_lanes(in.eps_2, i, m), in.load,
                   load_lanes(in.target, i, m));
}
template <class K> OperatingPoint<double> solve_one(const K& k, const ForwardView& in, Index i) {
  return k.forward(in.omega_e[i], in.eps_1[i], in.eps_2[i], in.load, in.target[i]);
}
template <class K> OperatingPoint<double> solve_one(const K& k, const InverseView& in, Index i) {
  return k.inverse(in.omega_e[i], in.omega_o[i], in.load, in.target[i]);
}

// The packets of points [b, e) of a forward batch.
template <class K> void solve_range(const K& k, const ForwardView& in, PointTable& out, Index b, Index e, bool streamed) {
  for (Index i = b; i < e; i += kLanes) {
    const Index m = std::min<Index>(kLanes, e - i);
    if (streamed) store_lanes<true>(out, solve_lanes(k, in, i, m), i, m);
    else store_lanes<false>(out, solve_lanes(k, in, i, m), i, m);
  }
}

// The packets of points [b, e) of an inverse batch. Each packet is solved from the lossless
// guess for kFirstIterations Newton iterations; lanes still iterating then (near lockup, the
// points with no solution, which run to max_iterations) are queued and resumed kLanes at a
// time, so that a packet does not pay for its worst lane. Lanes are independent and a resumed
// Newton solve ends where an uninterrupted one does (newton2), so every point's numbers are
// those of inverse().
// In a table streamed past the caches, a packet with queued lanes is staged (in cache, up to
// kStagedPackets of them) and stored once they are done: rewriting a queued lane's row there
// cost a miss per field. A table in cache is written directly, and a queued lane's row again
// (staging every packet cost 5–13 %).
constexpr int kFirstIterations = 10;  // nearly every lane converges in 3–8
constexpr int kStagedPackets = 16;    // about 40 kB of OperatingPoint<Lanes>
template <class K> void solve_range(const K& k, const InverseView& in, PointTable& out, Index b, Index e, bool streamed) {
  using Newton = detail::NewtonResult<Lanes>;
  struct Pending {
    Index i = 0;          // the point's row
    int slot = 0, l = 0;  // its staged packet and lane
    double x = 0, p = 0, iterations = 0;
  };
  std::vector<OperatingPoint<Lanes>> stage(streamed ? static_cast<std::size_t>(kStagedPackets) : 0);
  std::array<Pending, kLanes> slow;  // the queued lanes
  int queued = 0;
  const int cap = std::min(kFirstIterations, k.options.max_iterations);
  const bool capped = cap < k.options.max_iterations;
  // Writes lane l of the queue's packet into its point's staged packet, or its row.
  const auto write = [&](const OperatingPoint<Lanes>& op) {
    for (int l = 0; l < queued; ++l) {
      const Pending& x = slow[std::size_t(l)];
      if (streamed)
        for_each_field([&](const char*, Lanes& to, const Lanes& v) { to.set(x.l, v[l]); }, stage[std::size_t(x.slot)], op);
      else
        for_each_field([&](const char*, Eigen::ArrayXd& col, const Lanes& v) {
          if (col.size() != 0) col[x.i] = v[l];  // (a column not asked for is empty)
        }, out, op);
    }
  };
  // The queued lanes as a packet (a short queue repeats its last lane), resumed and written.
  const auto resume = [&] {
    Lanes w_e, w_o, target;
    Newton n;
    for (int l = 0; l < kLanes; ++l) {
      const Pending& x = slow[std::size_t(std::min(l, queued - 1))];
      w_e.set(l, in.omega_e[x.i]);
      w_o.set(l, in.omega_o[x.i]);
      target.set(l, in.target[x.i]);
      n.x.set(l, x.x);
      n.p.set(l, x.p);
      n.iterations.set(l, x.iterations);
      n.converged.m[l] = 0;
    }
    k.inverse_resume(w_e, w_o, in.load, target, cap + 1, n);
    write(k.finish_inverse(w_e, w_o, n));
    queued = 0;
  };
  // Streamed: the staged packets (those with queued lanes) and their rows.
  std::array<std::pair<Index, Index>, kStagedPackets> staged_rows;
  int staged = 0;
  const auto flush = [&] {
    if (queued > 0) resume();
    for (int j = 0; j < staged; ++j)
      store_lanes<true>(out, stage[std::size_t(j)], staged_rows[std::size_t(j)].first, staged_rows[std::size_t(j)].second);
    staged = 0;
  };
  for (Index i = b; i < e; i += kLanes) {
    const Index m = std::min<Index>(kLanes, e - i);
    const Lanes w_e = load_lanes(in.omega_e, i, m), w_o = load_lanes(in.omega_o, i, m), target = load_lanes(in.target, i, m);
    const Newton n = k.inverse_begin(w_e, w_o, in.load, target, cap);
    const num::mask_t<Lanes> slow_lanes = capped ? K::pending(n) : num::mask_t<Lanes>{};
    bool queues = false;
    for (int l = 0; l < int(m); ++l) queues = queues || slow_lanes.m[l];
    const OperatingPoint<Lanes> op = k.finish_inverse(w_e, w_o, n);
    if (!queues) {
      if (streamed) store_lanes<true>(out, op, i, m);
      else store_lanes<false>(out, op, i, m);
      continue;
    }
    // The packet's row as it stands (staged if streamed); a queued lane's is written again.
    if (streamed) {
      if (staged == kStagedPackets) flush();
      stage[std::size_t(staged)] = op;
      staged_rows[std::size_t(staged)] = {i, m};
    } else {
      store_lanes<false>(out, op, i, m);
    }
    const int slot = streamed ? staged++ : 0;
    for (int l = 0; l < int(m); ++l) {
      if (!slow_lanes.m[l]) continue;
      slow[std::size_t(queued++)] = {.i = i + l, .slot = slot, .l = l, .x = n.x[l], .p = n.p[l], .iterations = n.iterations[l]};
      if (queued == kLanes) resume();
    }
  }
  flush();
}

// Threads for n points: no more than one per min_per_thread points.
int batch_threads(Index n, const BatchOptions& o) {
  const std::size_t per = std::max<std::size_t>(o.min_per_thread, 1);
  return std::max(1, std::min(resolve_threads(o.threads), int((std::size_t(n) + per - 1) / per)));
}

template <class View>
bool run_batch(const Transmission<double>& t, const View& in, PointTable& out, const BatchOptions& o) {
  o.validate();
  check(in);
  const Index n = in.n;
  resize(out, n, o.columns);
  const int threads = batch_threads(n, o);
  const bool streamed = table_bytes(n, o.columns) > kStreamBytes;
  return with_kernel(t, o.solver, [&](const auto& k) {
    return parallel_for(
        std::size_t(n), threads, std::size_t(kLanes) * 64,
        [&](std::size_t b, std::size_t e) {
          solve_range(k, in, out, Index(b), Index(e), streamed);
          if (streamed) _mm_sfence();  // the streamed stores are seen before the join
        },
        o.cancel);
  });
}

// Rows [b, b + n) of a view, as a view.
ForwardView rows_of(const ForwardView& v, Index b, Index n) {
  return {v.load, n, v.omega_e + b, v.eps_1 + b, v.eps_2 + b, v.target + b};
}
InverseView rows_of(const InverseView& v, Index b, Index n) { return {v.load, n, v.omega_e + b, v.omega_o + b, v.target + b}; }

template <class View>
bool run_chunked(const Transmission<double>& t, const View& in, const ChunkSink& sink, const BatchOptions& o, Index chunk) {
  o.validate();
  check(in);
  require_option(chunk >= 1 && chunk <= (Index(1) << 24), "evaluate_chunked chunk", double(chunk),
                 "must be from 1 to 2^24 points");
  if (!sink) throw std::invalid_argument("evaluate_chunked: no sink");
  const Index n = in.n;
  const int threads = batch_threads(n, o);
  return with_kernel(t, o.solver, [&](const auto& k) {
    return parallel_for(
        std::size_t(n), threads, std::size_t(chunk),
        [&](std::size_t b, std::size_t e) {
          // The thread's chunk table, reused from chunk to chunk and from call to call: it
          // stays in cache, and the rows are written there instead of streamed to memory.
          thread_local PointTable part;
          thread_local Columns part_columns;
          if (part.eta.size() < chunk || !(part_columns == o.columns)) {
            resize(part, chunk, o.columns);
            part_columns = o.columns;
          }
          const Index m = Index(e - b);
          solve_range(k, rows_of(in, Index(b), m), part, 0, m, false);
          sink(part, Index(b), m);
        },
        o.cancel);
  });
}

template <class View>
void run_scalar(const Transmission<double>& t, const View& in, PointTable& out, const SolverOptions& o) {
  o.validate();
  check(in);
  const Index n = in.n;
  resize(out, n);
  with_kernel(t, o, [&](const auto& k) {
    for (Index i = 0; i < n; ++i) store_scalar(out, solve_one(k, in, i), i);
    return 0;
  });
}

// The base transmission with lanes i..i+m of the design table.
Transmission<Lanes> design_lanes(const Transmission<double>& base, const DesignBatch& d, Index i, Index m) {
  const auto c = [](double v) { return num::constant<Lanes>(v); };
  Transmission<Lanes> t;
  std::visit(
      [&](const auto& circuit) {
        using C = std::decay_t<decltype(circuit)>;
        const GearEfficiencies<Lanes> eta{c(circuit.eta.eta_1), c(circuit.eta.eta_2), c(circuit.eta.eta_mech)};
        const Lanes k_p = load_lanes(d.k_p, i, m), k_2 = load_lanes(d.k_2, i, m), k_hm = load_lanes(d.k_hm, i, m);
        if constexpr (std::is_same_v<C, OutputCoupled<double>>) t.circuit = OutputCoupled<Lanes>{k_p, k_2, k_hm, eta};
        else t.circuit = InputCoupled<Lanes>{k_p, k_2, k_hm, eta};
      },
      base.circuit);
  t.unit_1 = {load_lanes(d.D_1, i, m), cast_model<Lanes>(base.unit_1.loss_model), c(base.unit_1.max_speed)};
  t.unit_2 = {load_lanes(d.D_2, i, m), cast_model<Lanes>(base.unit_2.loss_model), c(base.unit_2.max_speed)};
  t.fluid = {c(base.fluid.viscosity), c(base.fluid.density), c(base.fluid.bulk_modulus)};
  t.limits = {c(base.limits.dp_max), c(base.limits.power_in_max)};
  return t;
}

}  // namespace

bool evaluate_designs(const Transmission<double>& base, const DesignBatch& designs, const ForwardBatch& points,
                      PointTable& out, const BatchOptions& o) {
  HMT_DISPATCH(designs, base, designs, points, out, o);
  o.validate();
  const ForwardView pts = view_of(points);
  const Index n = pts.n;
  require_length(designs.k_p, n, "k_p");
  require_length(designs.k_2, n, "k_2");
  require_length(designs.k_hm, n, "k_hm");
  require_length(designs.D_1, n, "D_1");
  require_length(designs.D_2, n, "D_2");
  resize(out, n, o.columns);
  const int threads = batch_threads(n, o);
  return parallel_for(
      std::size_t(n), threads, std::size_t(kLanes) * 64,
      [&](std::size_t b, std::size_t e) {
        for (Index i = Index(b); i < Index(e); i += kLanes) {
          const Index m = std::min<Index>(kLanes, Index(e) - i);
          const Transmission<Lanes> t = design_lanes(base, designs, i, m);
          with_kernel(t, o.solver, [&](const auto& k) {
            store_lanes<false>(out, solve_lanes(k, pts, i, m), i, m);
            return 0;
          });
        }
      },
      o.cancel);
}

void resize(PointTable& table, Eigen::Index n, const Columns& columns) {
  int f = 0;
  for_each_field([&](const char*, Eigen::ArrayXd& col) { col.resize(columns.has(f++) ? n : 0); }, table);
}

int Columns::count() const {
  int c = 0, f = 0;
  for_each_field([&](const char*, const double&) { c += has(f++) ? 1 : 0; }, OperatingPoint<double>{});
  return c;
}

Columns Columns::of(const std::vector<std::string>& names) {
  Columns c;
  c.bits_ = 0;
  for (const std::string& name : names) {
    int f = 0, found = -1;
    for_each_field([&](const char* field, const double&) {
      if (name == field) found = f;
      ++f;
    }, OperatingPoint<double>{});
    if (found < 0) throw OptionError("BatchOptions.columns: unknown field \"" + name + "\" (the fields of OperatingPoint, as \"eta\")");
    c.bits_ |= std::uint64_t(1) << found;
  }
  return c;
}
Columns Columns::of(std::initializer_list<std::string_view> names) {
  std::vector<std::string> v;
  for (std::string_view n : names) v.emplace_back(n);
  return of(v);
}

OperatingPoint<double> row(const PointTable& table, Eigen::Index i) {
  OperatingPoint<double> op;
  for_each_field([&](const char*, double& v, const Eigen::ArrayXd& col) { v = col[i]; }, op, table);
  return op;
}

bool evaluate(const Transmission<double>& t, const ForwardBatch& in, PointTable& out, const BatchOptions& o) {
  return evaluate(t, view_of(in), out, o);
}
bool evaluate(const Transmission<double>& t, const InverseBatch& in, PointTable& out, const BatchOptions& o) {
  return evaluate(t, view_of(in), out, o);
}
bool evaluate(const Transmission<double>& t, const ForwardView& in, PointTable& out, const BatchOptions& o) {
  HMT_DISPATCH(forward, t, in, out, o);
  return run_batch(t, in, out, o);
}
bool evaluate(const Transmission<double>& t, const InverseView& in, PointTable& out, const BatchOptions& o) {
  HMT_DISPATCH(inverse, t, in, out, o);
  return run_batch(t, in, out, o);
}

bool evaluate_chunked(const Transmission<double>& t, const ForwardView& in, const ChunkSink& sink, const BatchOptions& o,
                      Eigen::Index chunk) {
  HMT_DISPATCH(forward_chunked, t, in, sink, o, chunk);
  return run_chunked(t, in, sink, o, chunk);
}
bool evaluate_chunked(const Transmission<double>& t, const InverseView& in, const ChunkSink& sink, const BatchOptions& o,
                      Eigen::Index chunk) {
  HMT_DISPATCH(inverse_chunked, t, in, sink, o, chunk);
  return run_chunked(t, in, sink, o, chunk);
}

void BatchOptions::validate() const {
  require_option(threads >= 0 && threads <= kMaxThreads, "BatchOptions.threads", threads, "must be 0 (all cores) to 1024");
  require_option(min_per_thread >= 1, "BatchOptions.min_per_thread", double(min_per_thread), "must be at least 1");
  require_option(columns.count() >= 1, "BatchOptions.columns", double(columns.count()), "must name at least one field");
  solver.validate();
}
void evaluate_scalar(const Transmission<double>& t, const ForwardBatch& in, PointTable& out, const SolverOptions& o) {
  run_scalar(t, view_of(in), out, o);
}
void evaluate_scalar(const Transmission<double>& t, const InverseBatch& in, PointTable& out, const SolverOptions& o) {
  run_scalar(t, view_of(in), out, o);
}

}  // namespace hmt
