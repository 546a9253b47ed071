#include "hmt/detail/kernel_table.hpp"
#include "hmt/kernel_build.hpp"
#include "hmt/quasi_static.hpp"

namespace hmt::kernel::detail {

std::uint64_t abi_signature() {
  // FNV-1a over the token and the sizes; compiled into the library and into every module.
  std::uint64_t h = 1469598103934665603ull;
  const auto mix = [&](std::uint64_t v) {
    for (int i = 0; i < 8; ++i) h = (h ^ ((v >> (8 * i)) & 0xff)) * 1099511628211ull;
  };
  for (const char* c = HMT_BUILD_TOKEN; *c; ++c) mix(std::uint64_t(*c));
  for (std::size_t s : {sizeof(Transmission<double>), sizeof(PointTable), sizeof(BatchOptions), sizeof(ForwardView),
                        sizeof(InverseView), sizeof(DesignBatch), sizeof(ForwardBatch), sizeof(PowertrainSpec<double>),
                        sizeof(WorkCycle), sizeof(SimulationOptions), sizeof(SimulationResult<double>),
                        sizeof(CycleBatchOptions), alignof(Eigen::Matrix4d), alignof(Eigen::Vector2d),
                        sizeof(Table)})
    mix(s);
  return h;
}

}  // namespace hmt::kernel::detail
