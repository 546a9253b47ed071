#pragma once
// Fitting loss-model coefficients to an efficiency map with Ceres.
//
// Residuals are on the unit's effective flow and torque (predicted by the same
// four-quadrant unit model `hmt steady` uses, hydrostatic_unit.hpp) or, selectably,
// on its η_v and η_hm; each kind is divided by its RMS residual from a first,
// scale-weighted pass — so both kinds count equally and the residuals are
// standardised for the covariance.
// Coefficients are searched in scaled form (c = scale·θ) with their physical
// bounds, from several physically scaled starts; standard errors come from
// ceres::Covariance at the optimum. Efficiency errors are evaluated on rows whose
// ideal flow and ideal torque are both at least 5 % of the map's largest.
#include <stdexcept>
#include <string>
#include <vector>

#include <ceres/types.h>

#include "hmt/fitting/efficiency_map.hpp"
#include "hmt/loss_models.hpp"
#include "hmt/options.hpp"

namespace hmt::fitting {

enum class ModelKind { constant, wilson, pourmovahed, schloesser, mccandlish_dorey, polynomial };

// Names accepted on the command line: "constant", "wilson", "pourmovahed", "schloesser",
// "mccandlish_dorey", "polynomial" (equations in loss_models.hpp and docs/loss-models.md).
ModelKind model_kind(const std::string& name);  // throws std::invalid_argument
const char* model_name(ModelKind k);
std::vector<ModelKind> all_models();
std::vector<std::string> coefficient_names(ModelKind k, int order = 3);

// Robust loss on the standardised residuals.
enum class RobustLoss { none, huber, cauchy };
// What the residuals are: effective flow and torque (every row), or η_v and η_hm (rows
// with ideal flow and torque ≥ 5 % of full scale). Either way each residual kind is
// standardised by its RMS after a first pass.
enum class Residuals { flow_torque, efficiency };
RobustLoss robust_loss(const std::string& name);  // "none", "huber", "cauchy"; throws OptionError
Residuals residuals_kind(const std::string& name);  // "flow_torque", "efficiency"; throws OptionError
const char* name_of(RobustLoss r);
const char* name_of(Residuals r);

struct FitOptions {
  RobustLoss robust = RobustLoss::none;
  double robust_scale = 2.0;    // in standard deviations; > 0
  int folds = 5;                // k of the k-fold cross-validation: 0 (none) or 2…50
  unsigned seed = 1;            // fold assignment
  int max_iterations = 200;     // per Ceres solve; 1…100000
  int order = 3;                // of the polynomial model (1…4)
  Residuals residuals = Residuals::flow_torque;
  // Throws OptionError naming the field and value; fit() calls it.
  void validate() const;
};

// A fit that could not be done: every start of a pass failed (Ceres' termination type and
// message are kept), or a cost evaluation threw (the message says what).
class FitError : public std::runtime_error {
 public:
  FitError(const std::string& what, ceres::TerminationType t) : std::runtime_error(what), termination(t) {}
  ceres::TerminationType termination;
};

struct Coefficient {
  std::string name;
  double value;
  double std_error;  // NaN when the covariance is rank deficient (e.g. a coefficient at its bound of 0)
};

struct ErrorStats {
  double Q_lpm = 0, M_Nm = 0, eta_v = 0, eta_hm = 0, eta_total = 0;
};

struct FitResult {
  ModelKind model;
  std::vector<Coefficient> coefficients;
  LossModel<double> loss;   // ready for hmt steady
  ErrorStats rmse, max_error, cv_rmse;
  int n_points = 0, n_rejected = 0, n_efficiency_points = 0;
  int iterations = 0;
  double final_cost = 0;
  // Information criteria with Gaussian residuals, a separate variance for flow and for
  // torque (so k = coefficients + 2 over 2·n_points observations).
  double aic = 0, bic = 0;
  std::string termination;  // Ceres' message of the final solve
  ceres::TerminationType termination_type = ceres::CONVERGENCE;  // of the final solve (NO_CONVERGENCE: iteration limit)
};

// Throws std::invalid_argument when too few rows remain for the model's coefficients,
// OptionError for invalid options, FitError when the fit fails (never a result with cost inf).
FitResult fit(const EfficiencyMap& map, ModelKind model, double D, const Fluid<double>& fluid, const FitOptions& o = {});

// Effective flow [m³/s] and shaft torque [N·m] a loss model predicts at a map row.
std::pair<double, double> predict_row(const LossModel<double>& m, const MapRow& r, double D, const Fluid<double>& fluid);

// ISO 4409 total efficiency of a row's flow and torque (pump: Q/Q_i·M_i/M, motor: the
// inverses); NaN where ideal flow or torque is zero.
double total_efficiency(const MapRow& r, double Q, double M, double D);

// Error statistics of a loss model on rows of a map.
ErrorStats error_stats(const std::vector<MapRow>& rows, const LossModel<double>& m, double D, const Fluid<double>& fluid,
                       bool max_instead_of_rms = false, int* n_eff = nullptr);

}  // namespace hmt::fitting
