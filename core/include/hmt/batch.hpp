#pragma once
// Batch evaluation of many operating points of one transmission.
//
// Layout: structure of arrays. Inputs are Eigen column arrays of equal length;
// the result is an OperatingPoint<Eigen::ArrayXd>, one column per field.
// Points are evaluated kLanes at a time through the same templated kernel as
// the scalar solve (steady_state.hpp), with no allocation and no virtual call
// per point, and in contiguous blocks over `threads` threads. The result does
// not depend on the thread count. Concurrent calls with distinct outputs are safe.
#include <atomic>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "hmt/steady_state.hpp"

namespace hmt {

using PointTable = OperatingPoint<Eigen::ArrayXd>;

// The columns a batch writes: every field (the default), or those named as for_each_field
// names them ("eta", "P_loss", "status"…); the others are left empty (size 0). A point is
// solved whole either way; fewer columns are less memory traffic (38 doubles a point when
// all are written): at 10⁶ points a whole table of four columns keeps most of the rate a
// chunked evaluation has (benchmarks/steady_state).
class Columns {
 public:
  Columns() = default;  // all
  // Throws OptionError naming an unknown field.
  static Columns of(std::initializer_list<std::string_view> names);
  static Columns of(const std::vector<std::string>& names);
  bool has(int field) const { return (bits_ >> field & 1u) != 0; }
  int count() const;
  bool operator==(const Columns&) const = default;

 private:
  std::uint64_t bits_ = ~std::uint64_t(0);
};

struct BatchOptions {
  int threads = 1;                    // 0: all hardware threads; at most kMaxThreads
  std::size_t min_per_thread = 4096;  // smaller batches stay on fewer threads; ≥ 1
  SolverOptions solver{};
  // Set (by another thread or a signal handler) to stop a long evaluation early: the
  // evaluators then return false and the table is only partly filled.
  const std::atomic<bool>* cancel = nullptr;
  Columns columns{};  // the fields written (evaluate, evaluate_chunked, evaluate_designs)
  static constexpr int kMaxThreads = 1024;
  void validate() const;  // throws OptionError (options.hpp)
};

struct ForwardBatch {
  Load load = Load::output_torque;
  Eigen::ArrayXd omega_e, eps_1, eps_2;
  Eigen::ArrayXd target;  // per load: M_o [N·m], M_e [N·m] or ω_o [rad/s]
};

struct InverseBatch {
  Load load = Load::output_torque;  // output_torque or engine_torque
  Eigen::ArrayXd omega_e, omega_o;
  Eigen::ArrayXd target;            // M_o or M_e [N·m]
};

// The same inputs as views of n values each in memory the caller owns (NumPy arrays, mapped
// files): evaluated in place, without a copy.
struct ForwardView {
  Load load = Load::output_torque;
  Eigen::Index n = 0;
  const double *omega_e = nullptr, *eps_1 = nullptr, *eps_2 = nullptr, *target = nullptr;
};
struct InverseView {
  Load load = Load::output_torque;
  Eigen::Index n = 0;
  const double *omega_e = nullptr, *omega_o = nullptr, *target = nullptr;
};

// Throws std::invalid_argument on mismatched input lengths, OptionError on invalid options.
// Returns false when o.cancel stopped the evaluation (rows are then only partly filled).
bool evaluate(const Transmission<double>& t, const ForwardBatch& in, PointTable& out, const BatchOptions& o = {});
bool evaluate(const Transmission<double>& t, const InverseBatch& in, PointTable& out, const BatchOptions& o = {});
bool evaluate(const Transmission<double>& t, const ForwardView& in, PointTable& out, const BatchOptions& o = {});
bool evaluate(const Transmission<double>& t, const InverseView& in, PointTable& out, const BatchOptions& o = {});

// A batch streamed through a consumer in chunks that stay in cache, end to end: the kernel
// fills a small table per chunk (one a thread, reused), and sink(part, first, count) takes its
// rows [0, count) — points [first, first + count) of the input — to reduce them or write them
// out before the next chunk overwrites them. A table of 10⁶ points written whole goes to
// memory and back (38 doubles a point); chunked, the rate stays that of 10⁴ points
// (benchmarks/steady_state). Each thread runs its chunks in order, so a sink must be safe for
// concurrent calls on distinct chunks (as writing rows it owns, or per-chunk partial sums);
// the numbers are those of evaluate(), whatever the thread count or chunk size.
// chunk: points per chunk, from 1 to 2^24 (4096: 38 fields in 1.2 MB).
// Returns false when o.cancel stopped the evaluation (some chunks then never reached sink).
using ChunkSink = std::function<void(const PointTable& part, Eigen::Index first, Eigen::Index count)>;
bool evaluate_chunked(const Transmission<double>& t, const ForwardView& in, const ChunkSink& sink, const BatchOptions& o = {},
                      Eigen::Index chunk = 4096);
bool evaluate_chunked(const Transmission<double>& t, const InverseView& in, const ChunkSink& sink, const BatchOptions& o = {},
                      Eigen::Index chunk = 4096);

// Plain scalar loop over the same points (reference and benchmark baseline).
void evaluate_scalar(const Transmission<double>& t, const ForwardBatch& in, PointTable& out, const SolverOptions& o = {});
void evaluate_scalar(const Transmission<double>& t, const InverseBatch& in, PointTable& out, const SolverOptions& o = {});

// Many designs at once: row i is design i (its gear ratios and displacements) at
// operating point i of `points`. The circuit type, loss models, fluid and limits
// come from `base`; the designs vary in lanes (P = Lanes in the kernel).
struct DesignBatch {
  Eigen::ArrayXd k_p, k_2, k_hm;  // k_2 is k_mp (output coupled) or k_m (input coupled)
  Eigen::ArrayXd D_1, D_2;        // displacements [m³/rad]
};
bool evaluate_designs(const Transmission<double>& base, const DesignBatch& designs, const ForwardBatch& points,
                      PointTable& out, const BatchOptions& o = {});

// Resizes every column of a table to n rows (those not in `columns` to none).
void resize(PointTable& table, Eigen::Index n, const Columns& columns = {});

// Row i of a table as a scalar operating point.
OperatingPoint<double> row(const PointTable& table, Eigen::Index i);

}  // namespace hmt
