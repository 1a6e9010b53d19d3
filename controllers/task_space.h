// The pieces the model-based feedback controllers share (osc, inverse_dynamics, curvature_pid;
// the lab's controllers, srl-ethz/3d-soft-trunk src/Controllers/): the damped pseudo-inverse,
// the tip's velocity-product acceleration J̇q̇, the reference's velocity and acceleration from a
// preview, the potential field around obstacles, and TorqueController, the base that turns a
// generalised force into a safe command.
#pragma once

#include <Eigen/Core>
#include <Eigen/SVD>
#include <string>
#include <vector>

#include "controllers/command_limiter.h"
#include "controllers/controller.h"
#include "model/arm_data.h"
#include "model/arm_model.h"
#include "model/statics.h"

namespace softmpc {

class StrictReader;

/// Damped pseudo-inverse with singular-value-dependent damping (Deo & Walker 1995; the lab's
/// rule): A = U Σ Vᵀ, A⁺ = V Σ_d Uᵀ with σ_d = σ / (σ² + δ) and δ = 0 for σ ≥ threshold, else
/// δ = (1 − (σ/threshold)²)·damping². Above the threshold it is the Moore–Penrose inverse;
/// below it the gain stays bounded (by 1 / (2·damping·…) at most) instead of growing as 1/σ.
void DampedPseudoInverse(const Eigen::MatrixXd& a, double threshold, double damping,
                         Eigen::MatrixXd& out);

/// The same with its buffers sized once for rows × cols matrices: Compute allocates nothing.
class DampedPseudoInverseSolver {
 public:
  DampedPseudoInverseSolver(int rows, int cols);
  void Compute(const Eigen::MatrixXd& a, double threshold, double damping, Eigen::MatrixXd& out);

 private:
  Eigen::JacobiSVD<Eigen::MatrixXd> svd_;
  Eigen::VectorXd sd_;
  Eigen::MatrixXd v_sd_;  ///< V Σ_d
};

/// The same damped rule for a symmetric positive semi-definite 3 × 3 matrix (its singular values
/// are its eigenvalues): fixed size, allocation-free.
Eigen::Matrix3d DampedInverse(const Eigen::Matrix3d& m, double threshold, double damping);

/// J̇(q, q̇) q̇ of the tip (world, m/s²): the tip acceleration at q̈ = 0. Central difference of
/// the tip Jacobian along q̇, (J(q + hq̇) − J(q − hq̇)) q̇ / (2h), with h‖q̇‖∞ = 1e-5 rad
/// (truncation ~1e-10 relative). Overwrites data's kinematics.
Eigen::Vector3d TipVelocityProductAcceleration(const ArmModel& model, ArmData& data,
                                               const Eigen::Ref<const Eigen::VectorXd>& q,
                                               const Eigen::Ref<const Eigen::VectorXd>& dq,
                                               Eigen::VectorXd& scratch_q);

/// r, ṙ, r̈ at the first preview point, preview points `period` apart: one-sided second-order
/// differences ṙ = (−3r₀ + 4r₁ − r₂)/(2T), r̈ = (r₀ − 2r₁ + r₂)/T² with 3 points; ṙ = (r₁ − r₀)/T,
/// r̈ = 0 with 2; ṙ = r̈ = 0 with 1. False if the preview is empty or not finite.
bool ReferenceDerivatives(const ReferencePreview& preview, double period, Eigen::Vector3d* r,
                          Eigen::Vector3d* dr, Eigen::Vector3d* ddr);

/// The lab's repulsive potential field around an obstacle: for a tip at x, d = ‖x − c‖ − radius,
/// acceleration strength / d along (x − c)/‖x − c‖ while d < cutoff, else 0 (d is floored at
/// 1 mm so a tip on or inside the sphere gets a large finite push out).
struct PotentialFieldOptions {
  double strength_m2ps2 = 0.11;  ///< the lab's 0.11 (m²/s²: strength / d is an acceleration)
  double cutoff_m = 0.5;         ///< the lab's 0.5 m
  double radius_m = 0.045;       ///< the lab's 0.045 m: used for centres given without a radius
  bool IsValid(std::string* why) const;
};
struct FieldSphere {
  Eigen::Vector3d centre;
  double radius_m = 0;
};
Eigen::Vector3d PotentialFieldAcceleration(const std::vector<FieldSphere>& spheres,
                                           const PotentialFieldOptions& options,
                                           const Eigen::Vector3d& tip);

/// Options every TorqueController has.
struct TorqueCommandOptions {
  double period_s = 0.02;
  /// Rate limit of the applied pseudo-pressures (Pa/s per entry; per step: this × period).
  /// A safety bound, not a tuning: the default 2e5 Pa/s moves p_max = 65 kPa in 0.33 s, slower
  /// than nothing the valves (≈ 0.1 s) can follow.
  double du_max_pa_per_s = 2e5;
  bool IsValid(std::string* why) const;
};
/// Reads period_s and du_max_pa_per_s (bounded at their keys).
void ReadTorqueCommandOptions(StrictReader& r, TorqueCommandOptions* o);

/// A controller whose law is a generalised force τ (the model's units, N·m per coordinate) that
/// the chambers must produce: u = A⁺ τ (least squares; exact with one section per segment), then
/// the CommandLimiter (finite, in the hexagons, rate-limited). A law that returns false or a
/// non-finite τ holds the previous command (fallback, status kInvalidInput).
class TorqueController : public Controller {
 public:
  void Reset(const Observation& first) final;
  const Command& Compute(const Observation& now, const ReferencePreview& ref) final;
  const ControllerStats& stats() const final { return stats_; }
  double period() const final { return command_options_.period_s; }
  int horizon() const override { return 0; }
  int preview_steps() const override { return 2; }
  /// The generalised force of the last step's law, before the command was limited.
  const Eigen::VectorXd& law_force() const { return tau_; }
  /// The pseudo-pressures of the last step's law, before the limiter.
  const Eigen::VectorXd& law_pressure() const { return u_law_; }

 protected:
  TorqueController(const ArmModel& model, const TorqueCommandOptions& options);
  /// The control law: τ at this instant (tau is sized nq). q, q̇ are finite and sized.
  virtual bool Law(const Observation& now, const ReferencePreview& ref, Eigen::VectorXd& tau) = 0;
  /// Called by Reset, after the command state is reset.
  virtual void ResetLaw(const Observation& first) { (void)first; }
  /// Called after the limiter with the law's u and the applied u (anti-windup hooks).
  virtual void AfterLimit(const Eigen::VectorXd& u_law, const Eigen::VectorXd& u_applied) {
    (void)u_law;
    (void)u_applied;
  }
  /// The measured tip if finite, else the forward kinematics in data_ (which Law has updated).
  Eigen::Vector3d TipOf(const Observation& now) const;
  /// data_'s g + K q at the q of the last UpdateModel (the lab's gravity and elastic compensation).
  void AddGravityElastic(const Eigen::Ref<const Eigen::VectorXd>& q, Eigen::VectorXd& tau) const;

  ArmModel model_;
  ArmData data_;

 private:
  TorqueCommandOptions command_options_;
  StaticsWorkspace statics_;  ///< its a_solve is A⁺
  CommandLimiter limiter_;
  Eigen::VectorXd tau_, u_law_, u_prev_, u_cand_;
  Command command_;
  ControllerStats stats_;
};

}  // namespace softmpc
