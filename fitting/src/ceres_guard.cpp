#include "hmt/fitting/ceres_guard.hpp"

namespace hmt::fitting {

struct CeresGuard::State {
  std::exception_ptr error;
  struct Abort final : ceres::IterationCallback {
    const State* s = nullptr;
    ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
      return s->error ? ceres::SOLVER_ABORT : ceres::SOLVER_CONTINUE;
    }
  } abort;
};

namespace {

class Wrapped final : public ceres::CostFunction {
 public:
  Wrapped(std::shared_ptr<std::exception_ptr> error, ceres::CostFunction* inner) : error_(std::move(error)), inner_(inner) {
    set_num_residuals(inner->num_residuals());
    *mutable_parameter_block_sizes() = inner->parameter_block_sizes();
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    if (*error_) return false;
    try {
      return inner_->Evaluate(parameters, residuals, jacobians);
    } catch (...) {
      *error_ = std::current_exception();
      return false;
    }
  }

 private:
  std::shared_ptr<std::exception_ptr> error_;  // aliases the guard's state
  std::unique_ptr<ceres::CostFunction> inner_;
};

}  // namespace

CeresGuard::CeresGuard() : state_(std::make_shared<State>()) { state_->abort.s = state_.get(); }

ceres::CostFunction* CeresGuard::wrap(ceres::CostFunction* cost) const {
  return new Wrapped(std::shared_ptr<std::exception_ptr>(state_, &state_->error), cost);
}
ceres::IterationCallback* CeresGuard::callback() const { return &state_->abort; }
bool CeresGuard::caught() const { return bool(state_->error); }
void CeresGuard::rethrow_if_caught() const {
  if (state_->error) std::rethrow_exception(state_->error);
}

}  // namespace hmt::fitting
