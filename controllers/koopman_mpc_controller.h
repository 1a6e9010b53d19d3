// Koopman MPC (issue 33, `koopman_mpc`): tip tracking on the lifted linear model of
// model/koopman_model.h (fitted by EDMD, identification/koopman_fit.h), one structured QP per
// step solved by the Riccati interior point (optimal_control/riccati_qp.h). No physics model in
// the loop: the arm model only gives the pressure limits (the hexagons) and the measured
// pressures' pseudo-pressures.
//
// Each step: the measured q, pressures and the controller's own history of q and of the applied
// commands are lifted to z_0; the QP over x_k = [z_k; u_{k−1}], k = 0..N (x_0 fixed), is
//
//   min Σ_{k=1..N} w_k ‖C z_k − r_k‖² + Σ_{k=0..N−1} du ‖u_k − u_{k−1}‖² + u ‖u_k‖²
//   s.t. z_{k+1} = A z_k + B u_k,  |u_k − u_{k−1}| ≤ Δu_max,  H u_k ≤ h (every segment's hexagon)
//
// (w_k = tip for k < N, tip_terminal at N). The first input is applied after the safe-command
// rules every controller obeys (controllers/command_limiter.h: finite, inside the hexagons,
// within Δu_max of the last command). Fallback: when the QP does not end Solved or Acceptable
// with its constraints met to 1e-6 (or the measurement is not finite), the last command is held
// (stats().fallback). The model's period must be the controller's.
#pragma once

#include <yaml-cpp/yaml.h>

#include <memory>
#include <string>

#include "controllers/command_limiter.h"
#include "controllers/controller.h"
#include "model/arm_model.h"
#include "model/koopman_model.h"
#include "optimal_control/riccati_qp.h"

namespace softmpc {

struct KoopmanMpcOptions {
  double period_s = 1.0 / 15.0;
  int horizon = 10;
  std::string model_file;                       ///< model.koopman: the lifted model's YAML
  std::shared_ptr<const KoopmanModel> model;    ///< loaded from model_file (or given)
  double weight_tip = 500.0;           ///< 1/m²
  double weight_tip_terminal = 500.0;  ///< 1/m²
  double weight_u = 1e-12;             ///< 1/Pa²
  double weight_du = 1e-10;            ///< 1/Pa²
  double du_max_pa = 10000.0;
  RiccatiQpOptions qp;
  bool IsValid(int nq, int nu, std::string* why) const;
};

/// Defaults, then the keys of `node` (strict; ConfigError names `source`); loads model.koopman
/// (relative paths from the working directory) and checks it against the arm.
KoopmanMpcOptions LoadKoopmanMpcOptions(const YAML::Node& node, const std::string& source,
                                        const ArmModel& arm);

class KoopmanMpcController : public Controller {
 public:
  KoopmanMpcController(const ArmModel& arm, const KoopmanMpcOptions& options);
  ~KoopmanMpcController() override;
  void Reset(const Observation& first) override;
  const Command& Compute(const Observation& now, const ReferencePreview& ref) override;
  const ControllerStats& stats() const override { return stats_; }
  double period() const override { return options_.period_s; }
  int horizon() const override { return options_.horizon; }
  std::string name() const override { return "koopman_mpc"; }
  std::string solver() const override { return "rti"; }
  /// The QP's planned inputs of the last step (u_0..u_{N−1}) before the limiter.
  const RiccatiQpSolution& plan() const { return solution_; }
  /// The lifted state z_0 of the last step.
  const Eigen::VectorXd& lifted_state() const { return z_; }

 private:
  bool Solve(const Observation& now, const ReferencePreview& ref);

  ArmModel arm_;
  KoopmanMpcOptions options_;
  CommandLimiter limiter_;
  Eigen::MatrixXd H_;
  Eigen::VectorXd h_;
  StageQp qp_;
  RiccatiQpSolver solver_;
  RiccatiQpSolution solution_;
  Eigen::MatrixXd past_q_, past_u_;  ///< column j: q_{k−1−j}, u_{k−1−j}
  Eigen::VectorXd z_, pressure_, u_prev_, u_cand_, tip_err_;
  Command command_;
  ControllerStats stats_;
};

}  // namespace softmpc
