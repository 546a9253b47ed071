#include "hmt/fitting/solver_logging.hpp"

#include <glog/logging.h>

namespace hmt::fitting {

void quiet_solver_logging() {
  // Without InitGoogleLogging glog writes no files; messages below minloglevel are dropped.
  FLAGS_minloglevel = google::GLOG_FATAL;
  FLAGS_stderrthreshold = google::GLOG_FATAL;
  FLAGS_logtostderr = false;
  FLAGS_alsologtostderr = false;
}

}  // namespace hmt::fitting
