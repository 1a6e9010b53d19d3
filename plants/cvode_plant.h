// CvodePlant: the full nonlinear augmented-rigid-body ODE of the arm (model/dynamics.h),
//
//   B(q) q̈ + c(q, q̇) + g(q) + K q + D q̇ = A_p p + J_tipᵀ f,      ṗ = (c_d(t) − p)/τ,
//
// with chamber pressures p as states, c_d the dead-time-delayed command (Actuator) and f an
// external tip force. Integrated by SUNDIALS CVODE (BDF, dense direct linear solver,
// difference-quotient Jacobian). The delay line lives outside the ODE: the integration is
// restarted (CVodeReInit) at the start of every Step() and wherever a delayed command changes,
// so the result depends only on the state at the start of the step (restores continue exactly).
//
// ODE state layout y (nq = plant model nq, nc = 3 per segment):
//   y[0, nq)            q        (rad)
//   y[nq, 2nq)          q̇        (rad/s)
//   y[2nq, 2nq + nc)    p        (Pa)
// PlantState.values: y, then f (3, N), then the Actuator state, then the Sensor state.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "model/arm_data.h"
#include "model/arm_model.h"
#include "plants/actuator.h"
#include "plants/options.h"
#include "plants/plant_core.h"

namespace softmpc {

class CvodePlant final : public PlantCore {
 public:
  static constexpr const char* kName = "cvode";

  /// `controller_arm` is the controller's model; the plant's own arm is derived from it by
  /// options.mismatch. Throws std::invalid_argument / ConfigError on invalid options. The plant
  /// starts at rest at q = 0 with zero pressures. The tip force (SetTipForce) enters as
  /// τ_ext = J_tipᵀ f.
  CvodePlant(const ArmModel& controller_arm, const CvodePlantOptions& options = {});
  ~CvodePlant() override;

  const CvodePlantOptions& options() const { return options_; }
  /// The true state.
  Eigen::Ref<const Eigen::VectorXd> q() const { return y_.head(model_.nq()); }
  Eigen::Ref<const Eigen::VectorXd> dq() const { return y_.segment(model_.nq(), model_.nq()); }
  Eigen::Ref<const Eigen::VectorXd> pressures() const { return y_.tail(model_.num_chambers()); }
  /// An extra generalised force (N m, one per curvature coordinate) added to the right-hand side
  /// beside J_tipᵀ f, held until changed (the twin's unexplained motion, plants/twin_plant.h).
  /// Not part of state(): whoever sets it sets it again after a Reset(). Size 0 clears it; a
  /// wrong size or a non-finite entry throws std::invalid_argument.
  void SetGeneralisedForce(const Eigen::Ref<const Eigen::VectorXd>& force_nm);
  /// Right-hand side evaluations so far (for benchmarks).
  long num_rhs_evaluations() const { return rhs_evaluations_; }
  /// CVODE's message for the last integrator failure (empty if none).
  const std::string& last_error() const;

  /// ẏ = f(y) with the delayed command `delayed` held (used by CVODE; exposed for tests).
  void Derivative(const Eigen::Ref<const Eigen::VectorXd>& y,
                  const Eigen::Ref<const Eigen::VectorXd>& delayed,
                  Eigen::Ref<Eigen::VectorXd> ydot);

 private:
  struct Cvode;
  // The own state: the ODE state y.
  int OwnStateSize() const override { return static_cast<int>(y_.size()); }
  std::vector<double> OwnState() const override;
  std::vector<double> OwnMovingState(const Eigen::Ref<const Eigen::VectorXd>& q,
                                     const Eigen::Ref<const Eigen::VectorXd>& dq,
                                     const Eigen::Ref<const Eigen::VectorXd>& p) const override;
  std::vector<double> OwnRestState(const Eigen::Ref<const Eigen::VectorXd>& q,
                                   const Eigen::Ref<const Eigen::VectorXd>& p) const override;
  void RestoreOwnState(const Eigen::VectorXd& own, const Eigen::Vector3d& tip_force) override;
  // A step: CVODE restarted at the step's start and at every delayed command change, each piece
  // integrated by Integrate(); rolled back on a failure.
  StepStatus Advance(double dt) override;
  bool Integrate(double t0, double t1);
  void MeasureTruth(Measurement* truth) override;

  CvodePlantOptions options_;
  ArmData data_;
  Actuator actuator_backup_;  // rollback on an integrator failure
  std::unique_ptr<Cvode> cvode_;
  Eigen::VectorXd y_, y_backup_, delayed_, tau_ext_, u_, ddq_;
  Eigen::VectorXd generalised_force_;  // size 0: none
  long rhs_evaluations_ = 0;
};

}  // namespace softmpc
