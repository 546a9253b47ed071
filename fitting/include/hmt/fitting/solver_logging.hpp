#pragma once
// Ceres reports through glog, which prints to stderr ("WARNING: Logging before
// InitGoogleLogging() …", "trust_region_minimizer.cc:95] Terminating: …"). A command line
// tool must not show that: the fit's result and its errors carry Ceres' termination type
// and message instead. quiet_solver_logging() keeps glog from printing anything below a
// fatal error and from writing log files. It changes glog's process-wide flags, so it is
// for programs (the `hmt` command calls it), not called by the library itself.
namespace hmt::fitting {

void quiet_solver_logging();

}  // namespace hmt::fitting
