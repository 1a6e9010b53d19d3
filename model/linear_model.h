// State-space model for MPC (the paper's state-space matrices), rebuilt at the measured state.
//
// State layout (nq = model.nq(), nu = model.nu()):
//   x[0, nq)          q
//   x[nq, 2nq)        q̇
//   x[2nq, 2nq+nu)    pseudo-pressures p_u (only with pressure states)
//
// Without pressure states:  ẋ = A_c x + B_c u + w,
//   A_c = [[0, I], [−B⁻¹K, −B⁻¹D]],  B_c = [[0], [B⁻¹A]],  w = [0; −B⁻¹(c + g)].
// With pressure states (first-order lag τ of the pseudo-pressures towards the command u):
//   q̈ = B⁻¹(A p_u − K q − D q̇ − c − g),  ṗ_u = (u − p_u)/τ.
// With linearize_gravity, A_c's q̇-row also carries −B⁻¹∂g/∂q (central differences of g) and w
// gains +B⁻¹(∂g/∂q)q₀, so the prediction is g's first-order expansion about the state q₀ of the
// last Dynamics() call instead of g frozen at q₀ (the paper's form).
// With disturbance_input, a generalized force d (N·m, nq) on the equation of motion enters as a
// further input: E_c = [0; B⁻¹; 0] (nx × nq) and its hold E_d (offset-free MPC,
// controllers/disturbance_estimator.h); the exponential's augmented matrix gains E_c's columns.
// With a residual (model/residual_model.h), the equation of motion gains r(q, q̇, u) on its
// right-hand side, linearised at (q₀, q̇₀, u₀): the q̈ rows of A_c gain B⁻¹∂r/∂q and B⁻¹∂r/∂q̇,
// the input (or, with pressure states, the pressure-state) columns B⁻¹∂r/∂u, and w gains
// B⁻¹(r₀ − ∂r/∂q q₀ − ∂r/∂q̇ q̇₀ − ∂r/∂u u₀) (kept with affine_term false: it is the residual's,
// not the gravity and Coriolis term). No residual: none of this runs.
// Zero-order hold over T_s: exp(T_s·[[A_c, B_c, w], [0, 0, 0]]) = [[A_d, B_d, w_d], [0, I, 0],
// [0, 0, 1]]; one matrix exponential, no inverse of A_c.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <memory>

#include "model/arm_data.h"
#include "model/arm_model.h"
#include "model/residual_model.h"

namespace softmpc {

struct LinearModelOptions {
  bool pressure_states = false;
  double pressure_tau_s = 0.06;  ///< τ of the pseudo-pressure lag (used with pressure_states)
  bool linearize_gravity = false;     ///< add −B⁻¹∂g/∂q to A_c (see above)
  double gravity_fd_step_rad = 1e-6;  ///< central-difference step for ∂g/∂q
  bool disturbance_input = false;     ///< also build E_c, E_d (see above)
  /// false: w = 0, the prediction without gravity and Coriolis terms (what the lab's robust MPC
  /// code did: its affine term was never filled in); the paper's formulation has it.
  bool affine_term = true;
  /// A learned residual generalised force (null: none), linearised with the rest (see above).
  std::shared_ptr<const ResidualModel> residual;
  bool IsValid(std::string* why) const;
};

struct LinearModel {
  double ts = 0;
  Eigen::MatrixXd Ac, Bc;
  Eigen::VectorXd wc;
  Eigen::MatrixXd Ad, Bd;
  Eigen::VectorXd wd;
  Eigen::MatrixXd Ec, Ed;  ///< generalized-force disturbance input (nx × nq; nx × 0 without)
  int nx() const { return static_cast<int>(Ac.rows()); }
  int nu() const { return static_cast<int>(Bc.cols()); }
};

/// exp(A) by scaling and squaring with the degree-13 Padé approximant (Higham, "The scaling and
/// squaring method for the matrix exponential revisited", SIAM J. Matrix Anal. Appl. 26, 2005:
/// A scaled by 2^−s so that ‖A‖₁ ≤ θ₁₃ = 5.37, then squared s times), with its buffers kept:
/// Compute allocates only when the size changes.
class MatrixExponentialWorkspace {
 public:
  /// out = exp(A) (square). A non-finite A gives a NaN out.
  void Compute(const Eigen::Ref<const Eigen::MatrixXd>& A, Eigen::MatrixXd* out);
  /// The exponential of the augmented matrix of a zero-order hold, M = [F G; 0 0] (F n×n,
  /// G n×p): exp(M) = [E H; 0 I], E = exp(F), H = ∫₀¹ exp(F s) ds G. The algorithm above on M
  /// (s from ‖M‖₁), its products done on the blocks: n³ + n²p multiply-adds each instead of
  /// (n + p)³. Non-finite input: NaN out. Compute is this with p = 0.
  void ComputeAugmented(const Eigen::Ref<const Eigen::MatrixXd>& F,
                        const Eigen::Ref<const Eigen::MatrixXd>& G, Eigen::MatrixXd* E,
                        Eigen::MatrixXd* H);

 private:
  // The blocks [X11 X12] of each power and polynomial (X11 n×n, X12 n×p); Compute's empty H.
  Eigen::MatrixXd F1_, F2_, F4_, F6_, G1_, G2_, G4_, G6_, T11_, T12_, U11_, U12_, V11_, V12_, W_,
      no_columns_;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu_f_;
};

/// Preallocated buffers for Linearize/Discretize: neither allocates once the outputs have their
/// sizes.
class LinearModelWorkspace {
 public:
  LinearModelWorkspace(const ArmModel& model, const LinearModelOptions& options);
  const LinearModelOptions& options() const { return options_; }
  int nx() const { return nx_; }
  /// Sizes out's matrices for this workspace.
  void Allocate(LinearModel* out) const;

 private:
  friend void Linearize(const ArmModel&, const ArmData&, const Eigen::Ref<const Eigen::VectorXd>&,
                        LinearModelWorkspace&, LinearModel*);
  friend void DiscretizeLinearized(const LinearModel&, double, LinearModelWorkspace&,
                                   LinearModel*);
  LinearModelOptions options_;
  int nq_, nu_, nx_, nd_;
  ArmData fd_data_;                          // gravity finite differences
  Eigen::MatrixXd dg_dq_, Binv_dg_;
  Eigen::VectorXd q_fd_, g_plus_;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu_B_;
  Eigen::MatrixXd Binv_K_, Binv_D_, Binv_A_, Binv_, identity_;
  Eigen::VectorXd Binv_cg_, cg_;
  Eigen::MatrixXd M_, E_;  // the augmented matrix's top rows and its exponential's top right
  MatrixExponentialWorkspace exp_;
  ResidualWorkspace res_ws_;                 // the residual's value and Jacobians
  Eigen::VectorXd r_, Binv_r_;
  Eigen::MatrixXd dr_dq_, dr_ddq_, dr_du_, Binv_dr_;
};

/// Continuous (A_c, B_c, w) at the state of the last Dynamics() call on data; a residual (if
/// the options have one) is expanded about that state and the pseudo-pressures u0 (size nu).
void Linearize(const ArmModel& model, const ArmData& data,
               const Eigen::Ref<const Eigen::VectorXd>& u0, LinearModelWorkspace& ws,
               LinearModel* out);
/// The same with u0 = 0 (without a residual u0 is not used).
void Linearize(const ArmModel& model, const ArmData& data, LinearModelWorkspace& ws,
               LinearModel* out);
/// The exact zero-order hold of continuous's (A_c, B_c, w) for sample time ts (> 0): fills out's
/// A_d, B_d, w_d and copies the continuous part. Linearize once, then hold over several ts.
void DiscretizeLinearized(const LinearModel& continuous, double ts, LinearModelWorkspace& ws,
                          LinearModel* out);
/// Linearize, then the exact zero-order hold for sample time ts (> 0).
void Discretize(const ArmModel& model, const ArmData& data, double ts, LinearModelWorkspace& ws,
                LinearModel* out);
/// The same with the residual expanded about the pseudo-pressures u0.
void Discretize(const ArmModel& model, const ArmData& data,
                const Eigen::Ref<const Eigen::VectorXd>& u0, double ts, LinearModelWorkspace& ws,
                LinearModel* out);

/// exp(M) (MatrixExponentialWorkspace with buffers of its own: allocates).
void MatrixExponential(const Eigen::Ref<const Eigen::MatrixXd>& M, Eigen::MatrixXd* out);

}  // namespace softmpc
