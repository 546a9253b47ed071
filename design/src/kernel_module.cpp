// The entry table of a kernel module (hmt/kernel.hpp): this file, with the library's sources,
// compiled for one instruction set into libhmt_kernel_<isa>.so, of which only
// hmt_kernel_table is visible. Every entry calls the module's own copy of the function the
// library forwards (HMT_DISPATCH); qualified member calls, so that the module's copy runs.
#include "hmt/design/cycle_evaluator.hpp"
#include "hmt/design/evaluator.hpp"
#include "hmt/design/layout_design.hpp"
#include "hmt/detail/kernel_table.hpp"
#include "hmt/quasi_static.hpp"

#ifndef HMT_KERNEL_ISA
#error "a kernel module is compiled with HMT_KERNEL_ISA"
#endif

namespace {

using namespace hmt;
using design::Evaluation;

const kernel::detail::Table table{
    kernel::detail::abi_signature(),
    HMT_KERNEL_ISA,
    kLanes,
    [](const Transmission<double>& t, const ForwardView& in, PointTable& out, const BatchOptions& o) {
      return evaluate(t, in, out, o);
    },
    [](const Transmission<double>& t, const InverseView& in, PointTable& out, const BatchOptions& o) {
      return evaluate(t, in, out, o);
    },
    [](const Transmission<double>& t, const ForwardView& in, const ChunkSink& sink, const BatchOptions& o,
       Eigen::Index chunk) { return evaluate_chunked(t, in, sink, o, chunk); },
    [](const Transmission<double>& t, const InverseView& in, const ChunkSink& sink, const BatchOptions& o,
       Eigen::Index chunk) { return evaluate_chunked(t, in, sink, o, chunk); },
    [](const Transmission<double>& t, const DesignBatch& d, const ForwardBatch& p, PointTable& out,
       const BatchOptions& o) { return evaluate_designs(t, d, p, out, o); },
    [](const PowertrainSpec<double>& m, const WorkCycle& c, const SimulationOptions& o) { return simulate(m, c, o); },
    [](const std::vector<PowertrainSpec<double>>& m, const WorkCycle& c, const SimulationOptions& o,
       const CycleBatchOptions& b) { return simulate_batch(m, c, o, b); },
    [](const design::DutyEvaluator& e, const double* x, bool d) { return e.DutyEvaluator::evaluate(x, d); },
    [](const design::DutyEvaluator& e, const double* x, int count, int threads) {
      return e.DutyEvaluator::evaluate_batch(x, count, threads);
    },
    [](const design::CycleEvaluator& e, const double* x, bool d) { return e.CycleEvaluator::evaluate(x, d); },
    [](const design::LayoutEvaluator& e, const double* x, bool d) { return e.LayoutEvaluator::evaluate(x, d); },
};

}  // namespace

extern "C" __attribute__((visibility("default"))) const hmt::kernel::detail::Table* hmt_kernel_table() { return &table; }
