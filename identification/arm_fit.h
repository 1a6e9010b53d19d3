// Arm dynamics identification: per segment stiffness k_s, damping d_s, actuation gain a_s and
// optionally the chamber directions C_s, from logged q (and q̇ if logged) and chamber pressures.
//
// Model (docs/design.md): B(q) q̈ + c(q, q̇) + g(q) = F_θ(q, q̇, p), where for section i of segment s
// (S_s sections)
//   F_θ,i = a_s C_s(ψ_s) p_s − S_s k_s q_i − S_s d_s q̇_i,   C_s(ψ) = [cos ψ_j; sin ψ_j]_{j=0..2}.
// Masses and geometry (hence B, c, g) are taken from the nominal arm and not fitted.
//
// Parameters: log k_s, log d_s, log a_s (positive by construction, no clipping) and, when
// fit_chamber_directions, the chamber angles ψ_s,j (unit columns of C_s, so a_s stays the gain;
// default ψ = 0°, 120°, 240°).
//
// Stage 1, equation error: Σ_k ‖W (B q̈ + c + g − F_θ)(q̄_k, q̄̇_k, q̄̈_k, p_k)‖² on smoothed
// q̄ and its derivatives (SmoothDerivatives). Cheap and convex-ish; biased by noise in q̄̈, so it
// only provides the starting point.
// Stage 2, output error by multiple shooting: the log is cut into windows of window_s; each
// window w has its own free initial state x_w = (q, q̇) and the model is integrated inside the
// residual (RK4, max_step_s) from x_w across the window; residuals are (q_sim − q_meas)/σ_q
// (and (q̇_sim − q̇_meas)/σ_q̇ when q̇ is logged) at every sample. Optionally, continuity
// residuals (x_w at its end − x_{w+1}) tie consecutive windows. Inside the residual the
// configuration-dependent terms are linearised about the smoothed trajectory:
//   B(q) q̈ + c + g ≈ ID(q̄, q̄̇, q̄̈) + H (q − q̄) + G (q̇ − q̄̇) + B(q̄)(q̈ − q̄̈),
// H = ∂ID/∂q, G = ∂ID/∂q̇ (central differences of Dynamics), which is exact to first order in the
// deviation from the data and keeps the residual cheap and auto-differentiable. After a solve,
// the linearisation is redone about the fitted window simulations and the fit repeated
// (relinearizations times), which removes the linearisation error and the noise of q̄̈. The final
// prediction errors (MultiStepPredictionError) use the full nonlinear model.
//
// Positivity and finiteness: the log-parameterisation keeps k, d, a > 0; the weak prior
// (prior_log_std) keeps an unidentifiable one from drifting to exp(−∞).
// Uncertainty: ceres::Covariance of the log-parameters, scaled by σ̂² = 2·cost/(m − n) (m
// residuals, n free parameters) and by the residual-correlation factor of
// residual_correlation.h (input noise filtered through the arm, unmodelled dynamics), mapped to
// k, d, a by σ_x = x σ_log x.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "identification/log.h"
#include "identification/smoothing.h"
#include "model/arm_model.h"

namespace softmpc {

struct ArmFitOptions {
  bool fit_stiffness = true;
  bool fit_damping = true;
  bool fit_actuation = true;
  bool fit_chamber_directions = false;
  bool equation_error = true;     ///< stage 1 (else start from the nominal arm)
  bool output_error = true;       ///< stage 2
  SmoothingOptions smoothing;
  double window_s = 0.3;          ///< multiple-shooting window length
  double max_gap_s = 0.2;         ///< longer sample intervals split the log (no window spans one)
  int min_window_samples = 4;
  double max_step_s = 0.004;      ///< RK4 step inside the residual
  double continuity_weight = 0;   ///< weight of the window-continuity residuals (0: off)
  double fd_step = 1e-6;          ///< central differences for H, G (rad, rad/s)
  /// Output-error solves after the first one, each re-linearised about the fitted simulation.
  int relinearizations = 1;
  /// A window is re-linearised only if its simulation stays this close to the logged q.
  double relinearize_max_deviation_rad = 0.05;
  /// Fit logged q̇ too when every log has it. Off by default: softmpc's q̇ is the estimator's
  /// low-pass filtered finite difference, whose lag would bias the damping.
  bool use_logged_dq = false;
  /// Weak Gaussian prior on the log-parameters around the nominal arm (and on the chamber
  /// angles around the nominal ones, in rad): residuals (x − x_nominal)/σ. Makes the estimate a
  /// MAP estimate that stays finite when the data cannot determine a parameter (closed-loop data
  /// of a real arm); negligible for informative data. 0 turns it off.
  double prior_log_std = 2.0;
  double prior_angle_std_rad = 3.14159;
  /// Correlation of the output-error residuals up to this lag inflates the reported std devs
  /// (residual_correlation.h); 0 turns the correction off.
  double correlation_lag_s = 0.2;
  int max_iterations = 100;
  double function_tolerance = 1e-10;   ///< Ceres stopping tolerances
  double parameter_tolerance = 1e-10;
  double gradient_tolerance = 1e-12;
  int num_threads = 1;
  /// Called with a line at the start of every stage and every 20 solver iterations ("output
  /// error, linearisation 1 of 2 (252 windows): iteration 20 of at most 100, cost 1.2e+05"), for
  /// progress lines; empty: not called.
  std::function<void(const std::string&)> progress;
  bool IsValid(std::string* why) const;
};

struct SegmentEstimate {
  double stiffness = 0, stiffness_std = 0;   ///< N·m/rad
  double damping = 0, damping_std = 0;       ///< N·m·s/rad
  double gain = 0, gain_std = 0;             ///< N·m/Pa
  Eigen::Vector3d angles_rad = Eigen::Vector3d::Zero(), angles_std_rad = Eigen::Vector3d::Zero();
};

struct ArmFitResult {
  ArmParams params;                 ///< nominal arm with the fitted entries replaced
  ArmParams equation_error_params;  ///< after stage 1
  std::vector<SegmentEstimate> segments;
  bool converged = false;           ///< the last solve ended with Ceres CONVERGENCE
  bool usable = false;              ///< the last solve's result is usable (may hit max_iterations)
  bool covariance_ok = false;
  bool angles_fitted = false;       ///< the chamber directions were free (fit_chamber_directions)
  int windows = 0, residuals = 0;
  double output_error_rms = 0;      ///< RMS of the unweighted q residuals of stage 2, rad
  double q_noise_rad = 0;           ///< σ_q used for weighting (from smoothing residuals)
  double std_inflation = 1;         ///< variance factor for residual correlation (in the stds)
  double seconds = 0;               ///< wall time of the whole fit
  std::string message;              ///< one line per solve: its stage and DescribeSolve's words
  std::string failure;              ///< !usable: the failed solve's stage and why (else "")
  std::string Report() const;       ///< parameter table with std devs and fit RMSE
};

/// Fits the arm of `nominal` to the logs (each needs q and chamber pressures; without measured
/// pressures the commanded ones pass through the nominal valves, ActualChamberPressures).
/// Cost: linear in the samples (their linearisation, one equation-error residual and one
/// output-error residual each per solver iteration, the covariance window by window) and in the
/// logged time (RK4 steps of max_step_s inside the windows); memory about 2 kB per sample for a
/// two-segment arm.
ArmFitResult FitArmDynamics(const ArmParams& nominal, const std::vector<TimeSeriesLog>& logs,
                            const ArmFitOptions& options = {});

}  // namespace softmpc
