#pragma once
// Exceptions never cross Ceres: cost functions are evaluated inside Ceres' solver loops,
// which have no exception path. A CeresGuard catches whatever a guarded cost function
// throws, keeps the first exception, makes that evaluation fail, makes every later one fail
// without calling the cost function, and stops the solve at its next iteration; after
// ceres::Solve (or Covariance::Compute) returns, rethrow_if_caught() surfaces the original
// exception. Copies share one state, which the wrapped cost functions and the callback hold
// too, so the guard may go out of scope before the problem does.
#include <exception>
#include <memory>

#include <ceres/cost_function.h>
#include <ceres/iteration_callback.h>

namespace hmt::fitting {

class CeresGuard {
 public:
  CeresGuard();
  // The cost function wrapped (the wrapper owns it).
  ceres::CostFunction* wrap(ceres::CostFunction* cost) const;
  // Aborts the solve once an exception was caught: add it to Solver::Options::callbacks
  // (it lives as long as this guard or any copy of it).
  ceres::IterationCallback* callback() const;
  bool caught() const;
  void rethrow_if_caught() const;

 private:
  struct State;
  std::shared_ptr<State> state_;
};

}  // namespace hmt::fitting
