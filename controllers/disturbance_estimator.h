// Offset-free MPC (Pannocchia & Rawlings 2003; Maeder, Borrelli & Morari 2009): constant
// disturbance parameters θ estimated together with the state by a Kalman filter on the augmented
// model, then held over the MPC's horizon, so that a model error leaves no steady tracking bias.
//
// Two disturbance models, alone or together (`model`):
//   generalized_force  a constant generalized force d (N·m, one per curvature coordinate) on the
//                      equation of motion, B q̈ = A u − K q − D q̇ − c − g + d;
//   input_gain         a relative error γ of the actuation gain per pseudo-pressure, B q̈ = A
//                      (I + diag γ) u − …: the form that stiffness, actuation and gravity errors
//                      take along a moving reference (they scale with the pressures), so it stays
//                      constant around a circle where an equivalent force d would rotate with it.
// In the discrete model (linear_model.h, disturbance_input: E_d the hold of [0; B⁻¹; 0])
//   x_{k+1} = A_d x_k + B_d u_k (+ B_1 u_{k−1}) + w_d + G_k θ,   θ_{k+1} = θ_k,
//   G_k = [E_d, E_d A diag(u_k)]   (the columns of the models in use; u_k the pseudo-pressure
//                                   acting over the period),
// augmented state z = [x; θ], measurement y = x (the estimated q and q̇ and, with pressure
// states, the measured pseudo-pressures):
//   predict:  z⁻ = F z + [input term; 0],  P⁻ = F P Fᵀ + W,  F = [[A_d, G_k], [0, I]]
//   update:   S = P⁻_xx + V,  L = P⁻[:, x] S⁻¹,  z = z⁻ + L (y − x⁻),
//             P = (I − L H) P⁻ (I − L H)ᵀ + L V Lᵀ
// with W = diag(process noise of q, q̇, p, θ) and V = diag(measurement noise of q, q̇, p), all
// per control step. The model is relinearised every step; F, G_k and the input term are the ones
// of the period the prediction covers. With constant θ, a constant reference and a stable loop
// the innovation vanishes at steady state, so the MPC's prediction with θ̂ is exact there and its
// fixed point has no tracking error (the offset-free property).
//
// Preallocated at construction; Update and Predict do not allocate.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <string>

namespace softmpc {

/// Noise levels are standard deviations (their squares are the filter's variances), per
/// control step for the process noise.
struct DisturbanceOptions {
  bool enabled = true;
  /// generalized_force | input_gain | force_and_gain (both)
  std::string model = "force_and_gain";
  /// Input of the time update without pressure states (robust_mpc): `measured`, the
  /// pseudo-pressures measured at the ends of each period (trapezoid), so the valves' lag and
  /// dead time, which that model leaves out, do not read as a disturbance (a period without
  /// measured pressures skips the time update and θ̂ holds); `commanded`, the commands sent.
  /// With pressure states the commands drive the modelled lag and the pressures are states.
  std::string input = "measured";
  /// The MPC starts its prediction (and the tube measures its deviation) from the filter's q̇
  /// instead of the estimator's finite difference, which lags by about half a control period.
  bool filtered_velocity = true;
  /// And from the filter's q instead of the estimator's: for a measured q whose noise the filter
  /// is told (measurement_q_rad), so that the noise does not reach the commands unfiltered.
  bool filtered_q = false;
  /// Task-space output disturbance (handled by the MPC, not by this filter): the measured tip
  /// (Observation::tip) minus the model's tip at the estimated q, first-order filtered with this
  /// time constant, is taken off the reference preview. Removes the offset left by a kinematic
  /// model error (a plant that does not bend with constant curvature); zero on a PCC plant.
  bool tip_offset = true;
  double tip_offset_time_constant_s = 0.2;
  double process_q_rad = 1e-5;           ///< process noise on q per step
  double process_dq_radps = 1e-3;        ///< on q̇
  double process_pressure_pa = 1e4;      ///< on the pressure states (the valve model is rough)
  /// Random walk per step of d (N·m, nq entries) and of γ (dimensionless, nu entries): how fast
  /// θ̂ may move. Larger follows a changing model error sooner and passes more noise.
  Eigen::VectorXd process_force_nm, process_gain;
  /// The control period the process noise above is given per step of (s); at another period T
  /// every process standard deviation is scaled by √(T / this), so that a random walk spreads as
  /// fast per second at any rate (MpcController does it). ≤ 0: per step at any rate.
  double process_noise_period_s = 0;
  double measurement_q_rad = 1e-4;       ///< estimated q
  double measurement_dq_radps = 1.0;     ///< estimated q̇ (a lagging filtered finite difference)
  double measurement_pressure_pa = 300;  ///< measured pseudo-pressures (sensors are accurate)
  double initial_force_nm = 0.01;        ///< standard deviation of d at Reset
  double initial_gain = 0.1;             ///< standard deviation of γ at Reset
  /// |d̂_i| ≤ max_force_nm, |γ̂_j| ≤ max_gain: what a model error can plausibly be, so a burst
  /// of bad measurements cannot wind the estimate up without limit.
  double max_force_nm = 0.3;
  double max_gain = 0.5;
  bool has_force() const { return model != "input_gain"; }
  bool has_gain() const { return model != "generalized_force"; }
  /// Empty if valid for an arm with nq curvature coordinates and nu pseudo-pressures, else the
  /// key (relative to `disturbance`) at fault, and why.
  std::string Invalid(int nq, int nu, std::string* why) const;
};

class DisturbanceEstimator {
 public:
  /// nx: the MPC state (q, q̇[, p]), all measured; nq, nu: curvature coordinates and
  /// pseudo-pressures. θ = [d (nq, with the force model); γ (nu, with the gain model)].
  DisturbanceEstimator(int nx, int nq, int nu, const DisturbanceOptions& options);

  /// Forgets everything: the next Update initialises x̂ at the measurement, θ̂ = 0.
  void Reset();
  /// Measurement update with y = x_meas (nx). Without a prediction since the last update (first
  /// step, or after Invalidate) x̂ restarts at the measurement and θ̂ keeps its value.
  void Update(const Eigen::Ref<const Eigen::VectorXd>& x_meas);
  /// Time update over one control step: Ad (nx×nx), G (nx×nθ, see above), input_term = B_d u
  /// + B_1 u_old + w_d (nx) of the input that acted. Non-finite data invalidate the prediction.
  void Predict(const Eigen::Ref<const Eigen::MatrixXd>& Ad, const Eigen::Ref<const Eigen::MatrixXd>& G,
               const Eigen::Ref<const Eigen::VectorXd>& input_term);
  /// The next Update has no prediction to correct (e.g. a step without a model).
  void Invalidate() { have_prediction_ = false; }

  int num_parameters() const { return nt_; }
  /// θ̂ = [d̂; γ̂] (the models in use).
  const Eigen::VectorXd& parameters() const { return theta_; }
  /// d̂ (N·m, nq; zeros without the force model) and γ̂ (nu; zeros without the gain model).
  const Eigen::VectorXd& force() const { return force_; }
  const Eigen::VectorXd& gain() const { return gain_; }
  const Eigen::VectorXd& state() const { return x_; }
  /// Covariance of [x; θ] after the last Update or Predict.
  const Eigen::MatrixXd& covariance() const { return P_; }
  /// y − x⁻ of the last Update (zeros without a prediction).
  const Eigen::VectorXd& innovation() const { return innovation_; }
  const DisturbanceOptions& options() const { return options_; }

 private:
  void Split();
  DisturbanceOptions options_;
  int nx_, nq_, nu_, nf_, ng_, nt_, nz_;
  bool initialized_ = false, have_prediction_ = false;
  Eigen::VectorXd x_, theta_, force_, gain_, bound_, w_diag_, v_diag_, innovation_, z_tmp_,
      dd_, theta0_var_;
  Eigen::MatrixXd P_, F_, FP_, S_, L_, LT_, LV_, ImLH_, tmp_;
  Eigen::LDLT<Eigen::MatrixXd> ldlt_;
};

}  // namespace softmpc
