// The cost terms the MPC variants compose (the paper's MPC cost and its penalised MPC). Node-vector
// layout: see ocp.h. Weights are diagonal and in SI units of the quantity they weigh.
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <string>
#include <vector>

#include "model/arm_data.h"
#include "model/arm_model.h"
#include "optimal_control/ocp.h"
#include "optimal_control/reference_preview.h"

namespace softmpc {

/// Task-space tracking (E(q_k) − r_k)ᵀ Q (E(q_k) − r_k) for k < N, and with Q_N at k = N.
/// E is the exact PCC tip position (model Kinematics), ∂E/∂q its tip Jacobian J. Gradient
/// 2JᵀQe (exact), Hessian 2JᵀQJ (Gauss-Newton). r_k for k = 0..N from set_reference().
class TipTrackingTerm : public OcpTerm {
 public:
  TipTrackingTerm(const ArmModel& model, const Eigen::Vector3d& q_diag,
                  const Eigen::Vector3d& q_terminal_diag);
  std::string name() const override { return "tip_tracking"; }
  bool ActiveAt(int, int) const override { return true; }
  HessianKind hessian_kind() const override { return HessianKind::kGaussNewton; }
  bool couples_state_and_input() const override { return false; }
  void Setup(const OcpDims& dims) override;
  double Evaluate(int k, const Eigen::Ref<const Eigen::VectorXd>& w, Eigen::VectorXd* grad,
                  Eigen::MatrixXd* hess) override;
  /// The kinematics of node k at w's q (tip, tip Jacobian and, with the second order, the
  /// Jacobians at q ± h e_j), kept per node: an Evaluate at the same q (bit for bit) reuses them,
  /// so the reference may change in between (Evaluate then gives exactly what it would have
  /// computed); any other q recomputes.
  void Prepare(int k, const Eigen::Ref<const Eigen::VectorXd>& w) override;
  /// Evaluates that found node k's kinematics kept (since construction).
  long reused_kinematics() const { return reused_; }
  /// r_k = points[min(k, size − 1)], k = 0..N. Returns false for an empty or non-finite preview.
  bool SetReference(const ReferencePreview& preview);
  const std::vector<Eigen::Vector3d>& reference() const { return reference_; }
  /// Adds to the Gauss-Newton Hessian the PSD part of the second-order term the Gauss-Newton
  /// model drops, 2 Π₊(Σ_i (Qe)_i ∇²E_i), ∇²E_i by central differences of the tip Jacobian. It
  /// matters where the tip cannot reach the reference (e large): there the dropped term adds
  /// curvature, and a Gauss-Newton step overshoots. Never less curvature than Gauss-Newton.
  /// Throws std::invalid_argument for more than 32 curvatures.
  void set_second_order(bool on);
  bool second_order() const { return second_order_; }

 private:
  ArmModel model_;
  ArmData data_;
  Eigen::Vector3d q_diag_, q_terminal_diag_;
  std::vector<Eigen::Vector3d> reference_;
  Eigen::MatrixXd WJ_;
  bool second_order_ = false;
  /// nq ≤ 32 (16 sections): the eigen solver's storage is then fixed (no allocation per step).
  using SmallMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 32, 32>;
  SmallMatrix H2_;  ///< the second-order term (nq × nq)
  Eigen::VectorXd qh_;
  Eigen::SelfAdjointEigenSolver<SmallMatrix> eig_;
  /// Node k's kinematics at q (Prepare / Evaluate).
  struct NodeKinematics {
    bool valid = false, second = false;  ///< second: plus and minus filled
    Eigen::VectorXd q;
    Eigen::Vector3d tip;
    Eigen::MatrixXd J;                        ///< 3 × nq
    std::vector<Eigen::MatrixXd> plus, minus;  ///< J(q ± h e_j), j = 0..nq − 1
  };
  /// Node k's kinematics at q, computed unless kept (*kept; with the second order's if
  /// `second`).
  const NodeKinematics& KinematicsAt(int k, const Eigen::Ref<const Eigen::VectorXd>& q,
                                     bool second, bool* kept);
  std::vector<NodeKinematics> nodes_;
  long reused_ = 0;
};

/// Joint-space tracking (q_k − q_ref,k)ᵀ W (q_k − q_ref,k), W_N at k = N. Exact Hessian.
class JointTrackingTerm : public OcpTerm {
 public:
  JointTrackingTerm(const Eigen::VectorXd& w_diag, const Eigen::VectorXd& w_terminal_diag);
  std::string name() const override { return "joint_tracking"; }
  bool ActiveAt(int, int) const override { return true; }
  HessianKind hessian_kind() const override { return HessianKind::kExact; }
  bool couples_state_and_input() const override { return false; }
  void Setup(const OcpDims& dims) override;
  double Evaluate(int k, const Eigen::Ref<const Eigen::VectorXd>& w, Eigen::VectorXd* grad,
                  Eigen::MatrixXd* hess) override;
  /// q_ref,k for k = 0..N (nq × (N+1)).
  Eigen::MatrixXd& reference() { return reference_; }

 private:
  Eigen::VectorXd w_diag_, w_terminal_diag_;
  Eigen::MatrixXd reference_;
};

/// Regularisation of one block of the node vector, Σ_i d_i w_{k,i}² for k < N. Exact Hessian.
class BlockRegularizationTerm : public OcpTerm {
 public:
  enum class Block { kVelocity, kInput };
  BlockRegularizationTerm(Block block, const Eigen::VectorXd& diag) : block_(block), diag_(diag) {}
  std::string name() const override {
    return block_ == Block::kVelocity ? "velocity_regularization" : "input_regularization";
  }
  bool ActiveAt(int k, int horizon) const override { return k < horizon; }
  HessianKind hessian_kind() const override { return HessianKind::kExact; }
  bool couples_state_and_input() const override { return false; }
  double Evaluate(int k, const Eigen::Ref<const Eigen::VectorXd>& w, Eigen::VectorXd* grad,
                  Eigen::MatrixXd* hess) override;

 private:
  Block block_;
  Eigen::VectorXd diag_;
};

/// q̇ regularisation q̇_kᵀ S q̇_k for k < N.
struct VelocityRegularizationTerm : BlockRegularizationTerm {
  explicit VelocityRegularizationTerm(const Eigen::VectorXd& s_diag)
      : BlockRegularizationTerm(Block::kVelocity, s_diag) {}
};

/// Input regularisation u_kᵀ R u_k for k < N (R in 1/Pa²).
struct InputRegularizationTerm : BlockRegularizationTerm {
  explicit InputRegularizationTerm(const Eigen::VectorXd& r_diag)
      : BlockRegularizationTerm(Block::kInput, r_diag) {}
};

/// Input-rate regularisation Δu_kᵀ R_Δ Δu_k, Δu_k = u_k − u_{k−1} (u_{−1} = applied command),
/// k < N. Exact Hessian.
class InputRateTerm : public OcpTerm {
 public:
  explicit InputRateTerm(const Eigen::VectorXd& r_diag) : r_diag_(r_diag) {}
  std::string name() const override { return "input_rate"; }
  bool ActiveAt(int k, int horizon) const override { return k < horizon; }
  HessianKind hessian_kind() const override { return HessianKind::kExact; }
  bool couples_state_and_input() const override { return false; }
  double Evaluate(int k, const Eigen::Ref<const Eigen::VectorXd>& w, Eigen::VectorXd* grad,
                  Eigen::MatrixXd* hess) override;

 private:
  Eigen::VectorXd r_diag_;
};

/// Deviation of the nominal initial state from the measurement, (x_0 − x_meas)ᵀ W (x_0 − x_meas),
/// at k = 0 only. Keeps the tube's free initial state from drifting towards the reference when
/// nothing requires it (which otherwise leaves a steady-state offset of the order of the box).
/// Exact Hessian.
class InitialStateTerm : public OcpTerm {
 public:
  explicit InitialStateTerm(const Eigen::VectorXd& w_diag) : w_diag_(w_diag), x_meas_(w_diag.size()) {
    x_meas_.setZero();
  }
  std::string name() const override { return "initial_state"; }
  bool ActiveAt(int k, int) const override { return k == 0; }
  HessianKind hessian_kind() const override { return HessianKind::kExact; }
  bool couples_state_and_input() const override { return false; }
  double Evaluate(int k, const Eigen::Ref<const Eigen::VectorXd>& w, Eigen::VectorXd* grad,
                  Eigen::MatrixXd* hess) override;
  Eigen::VectorXd& measurement() { return x_meas_; }

 private:
  Eigen::VectorXd w_diag_, x_meas_;
};

/// Obstacle penalty Σ_i L·exp(−l‖E(q_k) − o_i‖²) for k < N (and k = N if `terminal`). Gradient
/// exact; Hessian Jᵀ(∇²_E φ)J (Gauss-Newton in the kinematics: exact where ∇_E φ = 0, e.g. at
/// an obstacle centre). L (cost units), l (1/m²).
class ObstacleTerm : public OcpTerm {
 public:
  ObstacleTerm(const ArmModel& model, double weight, double sharpness, bool terminal = false);
  std::string name() const override { return "obstacle_penalty"; }
  bool ActiveAt(int k, int horizon) const override { return terminal_ || k < horizon; }
  HessianKind hessian_kind() const override { return HessianKind::kGaussNewton; }
  bool couples_state_and_input() const override { return false; }
  /// ∇²_E of a Gaussian bump is indefinite (negative across d = E − o), unless convexified.
  bool convex() const override { return convex_hessian_; }
  /// Each obstacle's ∇²_E φ replaced by its PSD part, the eigenvalue along d clipped at 0 and
  /// the two across it (−2lφ) dropped: φ·max(0, 4l² − 2l/‖d‖²)·d dᵀ.
  void RequestConvexHessian() override { convex_hessian_ = true; }
  void Setup(const OcpDims& dims) override;
  double Evaluate(int k, const Eigen::Ref<const Eigen::VectorXd>& w, Eigen::VectorXd* grad,
                  Eigen::MatrixXd* hess) override;
  std::vector<Eigen::Vector3d>& centers() { return centers_; }

 private:
  ArmModel model_;
  ArmData data_;
  double weight_, sharpness_;
  bool terminal_;
  bool convex_hessian_ = false;
  std::vector<Eigen::Vector3d> centers_;
  Eigen::MatrixXd HJ_;
};

}  // namespace softmpc
