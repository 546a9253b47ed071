#pragma once
// The entry points a kernel module exports (hmt/kernel.hpp), and the forwarding of the
// library's hot functions to the module in use. Internal: not part of the interface.
//
// What crosses between the library and a module are hmtkit's value types of double
// (transmissions, machines, views, tables, options, evaluators) whose layout does not depend
// on the instruction set: no lanes, and Eigen as in the baseline in every module — 16-byte
// alignment (EIGEN_MAX_ALIGN_BYTES=16; sizes checked below) and arrays from glibc's malloc
// (EIGEN_MALLOC_ALREADY_ALIGNED=1), so that what one side allocates the other may free. No
// module links Ceres or any other library built with other Eigen settings (the modules link
// with --no-undefined).
#include <cstdint>
#include <vector>

#include "hmt/batch.hpp"
#include "hmt/cycle_batch.hpp"
#include "hmt/simulation.hpp"

namespace hmt::design {
struct Evaluation;
class DutyEvaluator;
class CycleEvaluator;
class LayoutEvaluator;
}  // namespace hmt::design

namespace hmt::kernel::detail {

struct Table {
  std::uint64_t abi;  // abi_signature() of the build
  const char* isa;
  int lanes;
  bool (*forward)(const Transmission<double>&, const ForwardView&, PointTable&, const BatchOptions&);
  bool (*inverse)(const Transmission<double>&, const InverseView&, PointTable&, const BatchOptions&);
  bool (*forward_chunked)(const Transmission<double>&, const ForwardView&, const ChunkSink&, const BatchOptions&,
                          Eigen::Index);
  bool (*inverse_chunked)(const Transmission<double>&, const InverseView&, const ChunkSink&, const BatchOptions&,
                          Eigen::Index);
  bool (*designs)(const Transmission<double>&, const DesignBatch&, const ForwardBatch&, PointTable&, const BatchOptions&);
  SimulationResult<double> (*simulate)(const PowertrainSpec<double>&, const WorkCycle&, const SimulationOptions&);
  std::vector<SimulationResult<double>> (*simulate_batch)(const std::vector<PowertrainSpec<double>>&, const WorkCycle&,
                                                          const SimulationOptions&, const CycleBatchOptions&);
  design::Evaluation (*duty_evaluate)(const design::DutyEvaluator&, const double*, bool);
  std::vector<design::Evaluation> (*duty_evaluate_batch)(const design::DutyEvaluator&, const double*, int, int);
  design::Evaluation (*cycle_evaluate)(const design::CycleEvaluator&, const double*, bool);
  design::Evaluation (*layout_evaluate)(const design::LayoutEvaluator&, const double*, bool);
};

// The build's version and token, and the sizes of the types that cross: a module built
// apart from the library (another version, configuration or layout) is refused.
std::uint64_t abi_signature();

#ifdef HMT_KERNEL_MODULE
// Inside a module every function is its own kernel.
constexpr const Table* active() { return nullptr; }
#else
// The module in use; nullptr for the built-in SSE2 kernel.
const Table* active();
#endif

}  // namespace hmt::kernel::detail

// The first statement of a dispatched function: forwards the call to the module in use.
#define HMT_DISPATCH(entry, ...)                                                   \
  do {                                                                             \
    if (const auto* hmt_kernel_ = ::hmt::kernel::detail::active()) return hmt_kernel_->entry(__VA_ARGS__); \
  } while (0)
