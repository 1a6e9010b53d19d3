// Fit of the learned residual (model/residual_model.h) from logs: the generalised force the
// (identified) physics model does not explain, by equation error on smoothed derivatives,
//
//   r_k = B(q̄_k) q̄̈_k + c(q̄_k, q̄̇_k) + g(q̄_k) + K q̄_k + D q̄̇_k − A u_k,   u_k = C p_k,
//
// (q̄: the local-polynomial smooth of the logged q, identification/smoothing.h; p: the chamber
// pressures the arm felt, ActualChamberPressures), then a ridge regression of r on the features
// of x_k = [q̄_k; q̄̇_k; u_k]: W = argmin Σ‖r_k − W φ(z_k)‖² + λ N ‖W_{·,1:}‖² (the constant
// feature unpenalised), inputs scaled by their mean and std over the fit samples. A linear
// least squares (Eigen's LDLT of the normal equations). std_nm: the residual std per coordinate
// about the fit, √(SSR / (N − features)).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "identification/log.h"
#include "identification/simulation.h"
#include "identification/smoothing.h"
#include "model/arm_model.h"
#include "model/residual_model.h"

namespace YAML {
class Node;
}

namespace softmpc {

struct ResidualFitOptions {
  std::string features = "fourier";     ///< polynomial | fourier
  int degree = 2;                        ///< polynomial: total degree (1..4)
  int fourier_features = 200;            ///< fourier: M
  double fourier_bandwidth = 5.0;        ///< fourier: ω ~ N(0, I / bandwidth²) in scaled inputs
  std::uint64_t seed = 1;                ///< fourier: the draw of ω and the phases
  double ridge = 1e-3;                   ///< λ (relative to the mean feature power: λ N)
  /// false: the features leave q̇ out (r = r(q, u): no learned damping, which an equation-error
  /// fit on smoothed derivatives gets wrong enough to destabilise the arm's simulation).
  bool use_velocity = false;
  /// equation_error: the ridge regression on equation-error samples above. prediction_error:
  /// W minimises the open-loop prediction error of q over windows of window_s started every
  /// stride_s (from the smoothed state, with the log's pressures), to first order in the force:
  /// the force over a window is held at r(x_start) = W φ(z_start), and q(t_j) − q_phys(t_j) ≈
  /// S_j r with S_j = ∂q(t_j)/∂(constant force) by finite differences (one Gauss–Newton step
  /// of the output-error fit from r = 0, still a linear least squares in W).
  std::string target = "prediction_error";
  double window_s = 0.3;                 ///< prediction_error: window length
  double stride_s = 0.1;                 ///< prediction_error: window spacing
  double min_input_scale = 1e-6;         ///< floor of each input's std (a constant input)
  SmoothingOptions smoothing{0.1, 3, 3};  ///< q̄, q̄̇, q̄̈ of the logs
  double max_gap_s = 0.2;                ///< longer sample intervals split a log
  bool IsValid(std::string* why) const;
};

/// One candidate of a selection: the base options with some of the keys that shape the fitted
/// function changed (target, features, degree, fourier_features, fourier_bandwidth, seed,
/// ridge, use_velocity; the windows and smoothing stay the base's).
struct ResidualCandidate {
  std::string label;  ///< e.g. "prediction_error fourier 200 bw 5 (q, u) ridge 0.001"
  ResidualFitOptions options;
};

/// How `identify --fit residual` chooses its options (`selection:` of
/// config/identification/residual.yaml). none: the `residual_fit:` options as they are. cv:
/// leave-one-log-out cross-validation over the fit logs only: each candidate is fitted on all
/// fit logs but one and scored by the open-loop prediction RMSE of q on the one left out, at
/// horizon_s (windows every stride_s, as PredictionOptions); the scores pooled over the folds
/// (RMS over every predicted sample of every fold). A candidate whose fold predictions diverge
/// in more windows than the physics model's alone is not eligible; the eligible one with the
/// lowest pooled RMSE is chosen and refitted on all fit logs.
struct ResidualSelectionOptions {
  std::string method = "none";  ///< none | cv
  double horizon_s = 0.5;
  double stride_s = 0.25;
  std::vector<ResidualCandidate> candidates;  ///< cv: at least one
  bool IsValid(std::string* why) const;
};

/// Reads `residual_fit:` options (config/identification/residual.yaml) strictly over `o`, and
/// its `selection:` (candidates over the `residual_fit:` options read) into `selection` if not
/// null (read and checked either way). Throws ConfigError naming `source` and the key.
void LoadResidualFitOptions(const YAML::Node& node, const std::string& source,
                            ResidualFitOptions* o, ResidualSelectionOptions* selection = nullptr);

/// A one-line description of the options that shape the fitted function (the label of a
/// candidate).
std::string DescribeResidualOptions(const ResidualFitOptions& o);

/// Inputs x_k = [q; q̇; u] (N × (2nq + nu)) and targets r_k (N × nq) of a fit.
struct ResidualSamples {
  Eigen::MatrixXd x, r;
  int size() const { return static_cast<int>(x.rows()); }
  void Append(const ResidualSamples& other);
};

/// The equation-error samples of `model` on the logs (see above): every sample of every
/// contiguous piece (max_gap_s) with at least degree + 2 samples.
ResidualSamples EquationErrorSamples(const ArmModel& model, const std::vector<TimeSeriesLog>& logs,
                                     const SmoothingOptions& smoothing, double max_gap_s);

/// Ridge fit of r on the features of x (see above). nq, nu: the arm's. Throws
/// std::invalid_argument with fewer samples than features or a non-finite sample.
ResidualModel FitResidual(int nq, int nu, const ResidualSamples& samples,
                          const ResidualFitOptions& options);

/// The residual fitted to the prediction error of `model` on the logs (target prediction_error,
/// above); its input scaling and std_nm from the equation-error samples of the same logs.
ResidualModel FitResidualToPrediction(const ArmModel& model, const std::vector<TimeSeriesLog>& logs,
                                      const ResidualFitOptions& options);

/// The fit of options.target on the logs: FitResidualToPrediction, or FitResidual on the
/// equation-error samples of the logs.
ResidualModel FitResidualOn(const ArmModel& model, const std::vector<TimeSeriesLog>& logs,
                            const ResidualFitOptions& options);

struct ResidualCandidateScore {
  std::string label;
  double rmse_rad = 0;  ///< pooled over the folds
  int windows = 0, diverged = 0;
  bool eligible = false;
  std::string failure;  ///< a fold's fit refused (too few samples, singular): not eligible
};

struct ResidualSelection {
  int chosen = -1;                          ///< index into candidates (-1: none eligible)
  std::vector<ResidualCandidateScore> scores;
  ResidualCandidateScore physics;           ///< the model without a residual, same folds
  std::vector<std::string> logs;            ///< the sources of every log the selection read
};

/// Leave-one-log-out selection (ResidualSelectionOptions, method cv) over `logs` (at least 2;
/// the only data it reads). `prediction` gives the scoring's smoothing, gaps and simulation
/// (its horizon and stride are the selection's). Throws std::invalid_argument with fewer than 2
/// logs or no candidate.
ResidualSelection SelectResidualOptions(const ArmModel& model,
                                        const std::vector<TimeSeriesLog>& logs,
                                        const ResidualSelectionOptions& selection,
                                        const PredictionOptions& prediction,
                                        const std::function<void(const std::string&)>& progress = {});

/// RMS per coordinate of r_k − r̂(x_k) over the samples.
Eigen::VectorXd ResidualRms(const ResidualModel& model, const ResidualSamples& samples);

}  // namespace softmpc
