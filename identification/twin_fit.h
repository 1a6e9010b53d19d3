// The fits behind the twin plant (config/plants/twin.yaml, plants/twin_plant.h): the three parts
// the real arm shows and the identified arm model (config/arms/sopra_identified.yaml) lacks,
// each fitted from data/sopra on the equations the plant runs:
//
//  - valve_response (valve_step_log.csv): per chamber, the command c (piecewise constant) goes
//    through a lead, v = clamp(g·(c + k·(c − f)), 0, p_sat) with f a first-order low-pass of c
//    (time constant τ_o; f updated exactly per sample interval with c held, v held over it), then
//    a dead time T_d and a first-order lag τ give the chamber pressure.
//  - measurement (closed-loop MPC logs): white noise σ per coordinate, dropouts (rate, mean
//    duration), latency L.
//  - disturbance (closed-loop MPC logs): a generalised force d = ColouredNoise(σ_d, τ_d) per
//    coordinate (common/coloured_noise.h) sized so that the spread it causes matches the
//    identified arm's open-loop prediction error on the real logs.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "identification/arm_fit.h"
#include "identification/log.h"
#include "identification/simulation.h"
#include "identification/smoothing.h"
#include "model/arm_model.h"

namespace softmpc {

// ---------------------------------------------------------------------------------------------
// (a) valves

struct ValveResponse {
  double tau_s = 0.05, dead_time_s = 0.05;
  double overshoot = 0, overshoot_time_s = 0.05;
  double gain = 1, saturation_pa = 65000;
};

/// The model's output at each sample of one contiguous piece (time, command held over each
/// sample interval), the lag starting at y0 and the lead's low-pass at command[0]; the output is
/// y0 until time[0] + dead time.
Eigen::VectorXd SimulateValveResponse(const Eigen::Ref<const Eigen::VectorXd>& time,
                                      const Eigen::Ref<const Eigen::VectorXd>& command, double y0,
                                      const ValveResponse& valve);

struct TwinValveFitOptions {
  double huber_delta_pa = 3000;   ///< as PressureFitOptions (the log rings after each rise)
  double max_dead_time_s = 0.3;
  double max_overshoot = 3.0;
  double min_overshoot_time_s = 0.002, max_overshoot_time_s = 2.0;
  double min_step_pa = 1000;      ///< a command change larger than this is a step
  double transient_s = 1.0;       ///< rise / fall RMS over this long after each step
  int max_iterations = 200;
  bool IsValid(std::string* why) const;
};

struct TwinChamberValveFit {
  int chamber = -1;
  bool excited = false, converged = false;
  ValveResponse valve;                     ///< the fitted model (saturation as given)
  double fopdt_tau_s = 0, fopdt_dead_time_s = 0, fopdt_gain = 1;  ///< pressure_fit's baseline
  /// RMS of y − y_meas over transient_s after each rising / falling step, and over all samples.
  double fopdt_rise_rms_pa = 0, fopdt_fall_rms_pa = 0, fopdt_rms_pa = 0;
  double rise_rms_pa = 0, fall_rms_pa = 0, rms_pa = 0;
  int rise_samples = 0, fall_samples = 0, samples = 0;
  double max_measured_pa = 0;              ///< highest measured pressure of the chamber
  bool saturation_reached = false;         ///< the log reaches 0.98 × the saturation given
  std::string message;
};

struct TwinValveFit {
  std::vector<TwinChamberValveFit> chambers;
  std::string Report() const;
};

/// Fits every chamber of the valve log(s) (p_cmd and p_meas needed) by Ceres on the exact model
/// (Huber loss), started from pressure_fit's first-order-plus-dead-time fit on the same samples.
/// The saturation cannot be identified from steps that stay below it: it is kept at
/// saturation_pa (the arm's p_max) and saturation_reached tells whether the log gets there.
TwinValveFit FitTwinValves(const std::vector<TimeSeriesLog>& logs, double saturation_pa,
                           const TwinValveFitOptions& options = {});

// ---------------------------------------------------------------------------------------------
// (b) measurement

struct QNoiseEstimate {
  Eigen::VectorXd sigma_rad;     ///< white-noise σ per coordinate, corrected for the smoother
  Eigen::VectorXd raw_rms_rad;   ///< RMS of q − smooth(q)
  double variance_factor = 0;    ///< mean ‖e_k − S_k‖² of the smoother (raw² = factor · σ²)
  long samples = 0;
};

/// σ from the residual of the logged q about the local-polynomial smooth (smoothing.h): for white
/// noise E[r_k²] = σ² ‖e_k − S_k‖² with S the smoother's (linear) hat matrix, which is built by
/// smoothing unit impulses, so σ̂² = Σ r_k² / Σ ‖e_k − S_k‖². Pieces are smoothed in chunks of
/// at most 200 samples (residual and correction from the same chunk's smoother). Motion the polynomial does not
/// follow biases σ̂ up; a narrow window keeps that small.
QNoiseEstimate EstimateQNoise(const std::vector<TimeSeriesLog>& logs,
                              const SmoothingOptions& smoothing, double max_gap_s);

struct DropoutEstimate {
  double log_time_s = 0;
  int repeat_events = 0, repeat_rows = 0;   ///< runs of rows whose q repeats the previous row's
  int gap_events = 0;                       ///< sample intervals > gap_factor × median
  double gap_missing_s = 0;                 ///< Σ (gap − median interval)
  double rate_hz = 0, mean_s = 0;           ///< the estimate written to the twin
  std::string basis;                        ///< what it rests on
};

/// Dropouts as the twin makes them (the last frame held) show as runs of exactly repeated q; a
/// dropout of duration D covers D/Δt rows on average, so with R repeated rows in N runs,
/// μ = −Δt / ln(1 − N/R) (exponential durations, short ones seen in no row) and rate = R Δt / (μ T).
/// A logger that skipped rows instead shows timestamp gaps > gap_factor × the median interval:
/// each is an event of duration gap − median. Uses repeats if the logs have any, else gaps.
DropoutEstimate EstimateDropouts(const std::vector<TimeSeriesLog>& logs, double gap_factor = 2.0);

/// Where the logs' tip is against the kinematics of their q: motion capture gave both, and the
/// tip it measured is not the constant-curvature tip of the q it measured (the lab's tip frame,
/// the arms' departure from constant curvature). D_k = tip_k − tip(q_k) of `frames_model` (the
/// twin's measured arm), fitted by least squares as g(q) = C φ(q), φ = QuadraticFeatures
/// (model/residual_model.h), over every log with a tip; the rest per axis as a first-order coloured
/// noise: σ its std, τ = −Δt / ln ρ from its lag-one autocorrelation ρ at the logs' median
/// interval Δt (pieces as the other fits split them).
///
/// The rest r = D − g(q) also carries the q noise: D = tip(q_true) + offset − tip(q_true + n)
/// ≈ offset − J(q) n. With n white (σ_i per coordinate, independent) and the offset's rest a
/// coloured noise c per axis a, the autocovariances are γ(0) = Σ_i σ_i² J_ai² (averaged over the
/// samples) + γc(0) and γ(l) = γc(l) for l ≥ 1: the white part shows at lag 0 only. With c a
/// second-order autoregression (a damped oscillation: the logs' rest swings at about 2 Hz; or a
/// first-order decay), its Yule-Walker equations at lags 3 and 4 give its coefficients from
/// γ(1..4) and the one at lag 1 its variance γc(0), whatever the white part; the white part is
/// then r_k² − γc(0) ≈ Σ_i σ_i² J_ai(q_k)². The tip alone cannot tell the
/// coordinates' σ_i apart (the two segments' columns of J point nearly the same way), so
/// σ_i = s · shape_i with the shape given (`q_noise_shape`, e.g. the smoothing estimate's; empty:
/// all equal) and the one scale s by least squares over every sample and axis (s ≥ 0). That is
/// the noise of the logged q as the tip motion capture measured sees it, without the arm's own
/// motion, which the smoothing estimate (EstimateQNoise) counts as noise where its polynomial
/// does not follow it.
struct TipOffsetFit {
  Eigen::MatrixXd coefficients;               ///< 3 × features (m)
  Eigen::Vector3d mean_m = Eigen::Vector3d::Zero();      ///< mean of D
  Eigen::Vector3d raw_rms_m = Eigen::Vector3d::Zero();   ///< RMS of D per axis
  Eigen::Vector3d std_m = Eigen::Vector3d::Zero();       ///< std of D − g(q) per axis
  Eigen::Vector3d correlation_time_s = Eigen::Vector3d::Zero();
  /// The rest split into the q noise's white part and a coloured part (above).
  Eigen::VectorXd q_noise_rad;                                   ///< σ_i = s · shape_i
  Eigen::Vector3d coloured_std_m = Eigen::Vector3d::Zero();      ///< σ_c per axis
  Eigen::Vector3d coloured_correlation_time_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d white_rms_m = Eigen::Vector3d::Zero();         ///< √(mean Σ σ_i² J_ai²)
  Eigen::Matrix<double, 3, 5> rest_autocorrelation = Eigen::Matrix<double, 3, 5>::Zero();  ///< lags 0-4
  int samples = 0;
  std::string Report() const;
};

/// Throws std::invalid_argument when no log has tip and q columns (or too few samples for the
/// features).
TipOffsetFit FitTipOffset(const ArmModel& frames_model, const std::vector<TimeSeriesLog>& logs,
                          double max_gap_s = 0.2,
                          const Eigen::VectorXd& q_noise_shape = Eigen::VectorXd());

struct LatencyCurve {
  std::vector<double> latency_s, rmse_rad;
  std::vector<double> per_log_best_s;       ///< each log's own minimiser
  double best_s = 0, best_rmse_rad = 0;
  double relative_range = 0;                ///< (max − min) / min of the curve
  bool flat = false;                        ///< flat within noise (see FitLatency)
};

/// Prediction error of `model` (MultiStepPredictionError, its own valves) on the logs when the
/// logged q is taken as the state latency L ago: equivalent, for the LTI valves, to L of extra
/// dead time on every valve, which is how it is computed (no interpolation of the logged q).
/// Command latency and measurement latency are the same thing to these logs. The curve is called
/// flat if it varies by less than 2 % or the logs' own minimisers spread over more than half the
/// range.
LatencyCurve FitLatency(const ArmModel& model, const std::vector<TimeSeriesLog>& logs,
                        const PredictionOptions& prediction, double max_latency_s = 0.15,
                        double step_s = 0.01);

// ---------------------------------------------------------------------------------------------
// (b') the arm from run to run

/// Each log's own bending stiffness per segment (FitArmDynamics from `arm` on that log alone,
/// only the stiffness free), and from their spread the twin's arm_variation: the log-stiffness's
/// variance between the logs less the estimates' own mean variance (their std over the value,
/// squared), σ_s = √max(0, between − within). The logs are runs on different days and stretches
/// of the workspace; a log whose fit is not usable is left out (named in `skipped`).
struct ArmVariationFit {
  std::vector<std::string> logs;          ///< the logs fitted, in order
  std::vector<std::string> skipped;       ///< source: why
  Eigen::MatrixXd stiffness;              ///< logs × segments (N m/rad)
  Eigen::MatrixXd stiffness_std;          ///< the estimates' std
  Eigen::VectorXd between_log_std;        ///< std of ln k over the logs (n − 1)
  Eigen::VectorXd within_log_std;         ///< √ mean (std / k)²
  Eigen::VectorXd log_std;                ///< σ_s written to the twin
  std::string Report() const;
};

/// Throws std::invalid_argument when fewer than two logs give a usable fit. `options`' fit_*
/// flags are overridden (stiffness only).
ArmVariationFit FitArmVariation(const ArmParams& arm, const std::vector<TimeSeriesLog>& logs,
                                ArmFitOptions options);

// ---------------------------------------------------------------------------------------------
// (c) disturbance

struct DisturbanceFitOptions {
  std::vector<double> horizons_s = {0.1, 0.25, 0.5, 1.0, 2.0};
  double stride_s = 1.0;          ///< spacing of the prediction windows
  double max_gap_s = 0.2;         ///< no window spans a longer sample interval
  SmoothingOptions smoothing;     ///< start state from the smoothed q
  SimulationOptions simulation;
  double step_s = 0.01;           ///< the noise grid (twin.yaml disturbance.step_s)
  int seeds = 2;                  ///< noise realisations per window
  std::uint64_t seed = 1;
  std::vector<double> tau_grid_s = {0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0};
  double unit_std_nm = 0.002;     ///< σ of the per-channel response runs (responses scale by σ)
  /// Channels (coordinates) to fit; empty: all. Others get σ = 0.
  std::vector<int> channels;
  int verify_seeds = 4;           ///< realisations of the final joint check
  /// Called with a line per channel and correlation time, for progress lines.
  std::function<void(const std::string&)> progress;
  bool IsValid(std::string* why) const;
};

struct DisturbanceFit {
  std::vector<double> horizons_s;
  Eigen::MatrixXd real_rms_rad;      ///< horizons × nq: the identified arm's prediction error
  Eigen::MatrixXd target_rms_rad;    ///< the same with the measurement noise variance removed
  Eigen::MatrixXd twin_rms_rad;      ///< the fitted disturbance's spread (joint simulation)
  Eigen::VectorXd std_nm, correlation_time_s;
  int windows = 0;
  std::string Report() const;
};

/// Real curve: per window (stride_s, from the smoothed state, the logs' commands through the
/// model's valves) the deterministic simulation's error against the logged q at the sample
/// nearest each horizon, RMS over windows per coordinate. Twin curve: RMS over windows and
/// seeds of the same simulation with d = ColouredNoise minus without. Fitted by least squares on
/// log RMS over horizons and coordinates: responses to each channel alone with unit σ on a grid
/// of τ (their spreads add in variance and scale with σ for small d), a Ceres fit of (log σ,
/// log τ) on the grid interpolated in log τ, then one joint simulation at the fit (twin_rms_rad).
/// q_noise_rad (may be empty) is removed from the real curve in variance.
DisturbanceFit FitDisturbance(const ArmModel& model, const std::vector<TimeSeriesLog>& logs,
                              const Eigen::VectorXd& q_noise_rad,
                              const DisturbanceFitOptions& options = {});

// ---------------------------------------------------------------------------------------------
// the file

struct TwinParams {
  std::string arm_file;              ///< as written under mismatch.arm_file
  Eigen::VectorXd disturbance_std_nm, disturbance_correlation_time_s;
  double disturbance_step_s = 0.01;
  std::vector<ValveResponse> valves;
  Eigen::VectorXd q_noise_rad;
  double latency_s = 0, dropout_rate_hz = 0, dropout_mean_s = 0;
  TipOffsetFit tip;                  ///< coefficients 0 × 0: no tip_offset section
  std::string residual_file;         ///< as written under residual.file (relative to the file)
  /// The damping part's scale (fitted in closed loop by the figure twin_damping, not here); 0:
  /// the part is written off with scale 1.
  double damping_scale = 0;
  /// The arm_variation part's σ per segment (empty: no such section written).
  Eigen::VectorXd stiffness_log_std;
};

/// config/plants/twin.yaml's text (same keys and comments) with these numbers; `provenance` is
/// added as comment lines after the header.
std::string TwinYaml(const TwinParams& params, const std::string& provenance);

}  // namespace softmpc
