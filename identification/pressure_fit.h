// Valve and tube dynamics per chamber: first-order lag plus dead time, fitted to commanded
// versus measured chamber pressure.
//
// Model (one chamber, command u held constant between samples, zero-order hold):
//   τ ẋ(t) = g·u(t) − x(t),     y(t) = x(t − T_d),     x(t₀) = y_meas(t₀)
// The lag is integrated exactly between samples, and the delayed output x(t_k − T_d) is evaluated
// exactly at its continuous time inside a sample interval, so the cost is continuous in T_d and
// its derivative exists: the fit is not stuck on the sample grid. The gain g (close to 1)
// absorbs a static sensor/valve offset so that it does not bias τ.
//
// Parameters: θ = (log τ, T_d, g), τ > 0 by construction, 0 ≤ T_d ≤ max_dead_time_s as a bound.
// Cost: Σ_k ρ(r_k²), r_k = y(t_k) − y_meas(t_k), with a Huber loss of scale huber_delta_pa.
// Uncertainty: ceres::Covariance of θ scaled by the residual variance σ̂² = cost/(N − 3),
// mapped to τ by σ_τ = τ σ_logτ, and inflated for serially correlated residuals
// (residual_correlation.h; the factor is reported).
#pragma once

#include <cmath>

#include <functional>
#include <string>
#include <vector>

#include "identification/log.h"
#include "model/arm_model.h"

namespace softmpc {

/// The Huber loss as a residual for a least-squares solver: r where |r| ≤ δ, else the signed
/// √(2δ|r| − δ²), whose square is the Huber loss (shared by the valve fits and the twin's).
template <typename T>
T HuberResidual(const T& r, double delta) {
  using std::abs;
  using std::sqrt;
  T a = abs(r);
  if (a <= T(delta)) return r;
  T v = sqrt(2.0 * delta * a - delta * delta);
  return r < T(0) ? -v : v;
}

struct PressureFitOptions {
  double initial_tau_s = 0.05;
  /// Upper bound of the dead time (s); the fit uses at most the longest log piece's span.
  double max_dead_time_s = 0.3;
  /// Coarse scan of (τ, T_d) that picks the starting point of the continuous fit.
  double scan_dead_time_step_s = 0.01;
  std::vector<double> scan_tau_s = {0.01, 0.02, 0.04, 0.08, 0.16, 0.32};
  /// Residuals beyond this count linearly. The real valve log rings at the sample rate by
  /// ±100-150 mbar after a rise; 30 mbar (10 % of its steps) treats that ringing as outliers.
  double huber_delta_pa = 3000.0;
  bool fit_gain = true;
  bool fit_dead_time = true;         ///< false: pure lag (T_d = 0)
  /// A chamber whose command never changes by more than this is reported as not excited.
  double min_excitation_pa = 1000.0;
  /// Residual correlation up to this lag inflates the reported std devs
  /// (residual_correlation.h); 0 turns the correction off.
  double correlation_lag_s = 0.2;
  /// Also fit the richer lag + slow creep model (reported, not written to the arm YAML): a
  /// fraction β ≤ creep_max_fraction of the delayed command reaches the chamber through a second,
  /// slow lag τ_slow. On the real valve log it improves the robust RMS by ≤ 5 % with β ≤ 4 %:
  /// the data does not call for it (their 97 % plateau is a static gain, fitted by g).
  bool fit_creep = false;
  double creep_initial_tau_s = 1.0;
  double creep_initial_fraction = 0.0;  ///< 0: starts at the first-order optimum, so never worse
  double creep_max_fraction = 0.5;
  int max_iterations = 200;
  double function_tolerance = 1e-12;   ///< Ceres stopping tolerances
  double parameter_tolerance = 1e-12;
  double gradient_tolerance = 1e-14;
  /// Called with a line per chamber ("chamber 2 of 6: 100000 samples"), for progress lines.
  std::function<void(const std::string&)> progress;
  bool IsValid(std::string* why) const;
};

struct ChamberPressureFit {
  int chamber = -1;
  bool excited = false;     ///< false: no fit (the command never moved)
  bool converged = false;
  double tau_s = 0, dead_time_s = 0, gain = 1;
  double tau_std_s = 0, dead_time_std_s = 0, gain_std = 0;
  double std_inflation = 1;  ///< variance factor for residual correlation already in the stds
  double rmse_pa = 0;       ///< root-mean-square of y − y_meas over the fitted samples
  double robust_rms_pa = 0; ///< sqrt(Σ ρ(r_k²) / N): the fitted objective as an RMS
  int samples = 0;
  /// The same data fitted by a pure lag (T_d = 0, τ and g free, same loss): the baseline.
  double pure_lag_tau_s = 0, pure_lag_rmse_pa = 0, pure_lag_robust_rms_pa = 0;
  /// The lag + slow creep model (fit_creep), same data and loss.
  bool creep_fitted = false;
  double creep_tau_s = 0, creep_dead_time_s = 0, creep_tau_slow_s = 0, creep_fraction = 0,
         creep_gain = 1, creep_robust_rms_pa = 0;
  std::string message;
};

struct PressureFitResult {
  std::vector<ChamberPressureFit> chambers;
  std::string Report() const;   ///< one line per chamber
};

/// Samples [begin, end) of one log.
struct SampleRange {
  int begin = 0, end = 0;
  int size() const { return end > begin ? end - begin : 0; }
};

/// The samples each chamber's fit or validation uses: ranges[c][l] for chamber c in log l (an
/// empty range leaves that log out for that chamber). Intersected with the log's contiguous
/// pieces.
struct ChamberSamples {
  std::vector<std::vector<SampleRange>> ranges;
  /// Every sample of every log, for nc chambers.
  static ChamberSamples All(const std::vector<TimeSeriesLog>& logs, int nc);
};

/// A split of valve logs into samples to fit and samples held out to validate on; per chamber
/// and log the two ranges are disjoint.
struct ValveHoldout {
  ChamberSamples train, validate;
  /// Per chamber and log: the number of command steps found, and the time the split is at
  /// (NaN: nothing held out of that log for that chamber).
  std::vector<std::vector<int>> steps;
  std::vector<std::vector<double>> split_time_s;
  /// One line per chamber and log naming the training and the held-out samples.
  std::string Describe(const std::vector<TimeSeriesLog>& logs) const;
};

/// Holds out each chamber's last command step in every log. A step is a change of the command
/// between two samples larger than min_step_pa. The chamber's samples before the midpoint between
/// its last two steps are for training, the rest (from the middle of the last plateau, the last
/// step and what follows it) for validation. A chamber with fewer than two steps in a log keeps
/// all of that log for training and holds out none of it. On data/sopra/valve_step_log.csv (each
/// chamber stepped 0 → 300 mbar → 0 once) this fits each chamber on its rise and validates on
/// its fall.
ValveHoldout HoldOutLastStep(const std::vector<TimeSeriesLog>& logs, double min_step_pa);

/// Needs p_cmd and p_meas. Fits every chamber independently over all contiguous pieces of
/// every log (the logs must have the same number of chambers).
PressureFitResult FitPressureDynamics(const std::vector<TimeSeriesLog>& logs,
                                      const PressureFitOptions& options = {});
/// The same over only the samples `use` gives each chamber (ChamberSamples::ranges must have one
/// entry per chamber, each with one range per log).
PressureFitResult FitPressureDynamics(const std::vector<TimeSeriesLog>& logs,
                                      const PressureFitOptions& options,
                                      const ChamberSamples& use);

/// Prediction error of given valves (lag + dead time, gain 1 as in the arm YAML) on logged
/// commanded and measured pressures: each contiguous piece of the used samples simulated from
/// its first measured value. Plain RMS and the Huber-loss RMS sqrt(Σρ(r²)/N), per chamber and
/// over all.
struct ValveValidation {
  struct Chamber {
    long samples = 0;
    double rmse_pa = 0, robust_rms_pa = 0;
  };
  std::vector<Chamber> chambers;
  long samples = 0;
  double rmse_pa = 0, robust_rms_pa = 0;
};
ValveValidation ValidateValves(const std::vector<TimeSeriesLog>& logs,
                               const std::vector<ValveParams>& valves, double huber_delta_pa);
ValveValidation ValidateValves(const std::vector<TimeSeriesLog>& logs,
                               const std::vector<ValveParams>& valves, double huber_delta_pa,
                               const ChamberSamples& use);

/// The model's output y(t_k) for one piece (time, command), starting at y0; for tests and
/// for simulating commanded pressures through fitted valves.
Eigen::VectorXd SimulateValve(const Eigen::Ref<const Eigen::VectorXd>& time,
                              const Eigen::Ref<const Eigen::VectorXd>& command, double y0,
                              double tau_s, double dead_time_s, double gain = 1.0);

}  // namespace softmpc
