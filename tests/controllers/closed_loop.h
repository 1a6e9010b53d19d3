// Closed-loop test harness: a controller driving a simulated arm over a reference, with metrics
// and per-step admissibility checks of the applied command.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <vector>

#include "controllers/controller.h"
#include "model/arm_data.h"
#include "model/arm_model.h"
#include "plants/plant.h"

namespace softmpc::testing {

/// Valve dynamics of the simulated plant (per chamber): tau_s = 0 means ideal valves.
struct PlantSpec {
  double tau_s = 0;
  double dead_time_s = 0;
  double position_noise_m = 0;   ///< mocap noise σ per frame position component (CvodePlant only)
  double rotation_noise_rad = 0; ///< mocap noise σ per frame rotation-vector component (CvodePlant only)
  double pressure_noise_pa = 0;  ///< pressure sensor noise σ (CvodePlant only)
  /// ≥ 0: the plant (then always the Rk4Plant) fails to integrate every step from this time on
  /// (tests of the harness's step-status check).
  double fail_at_s = -1;
};

/// True when the harness drives the CvodePlant and can run the state estimator.
bool HaveCvodePlant();

/// The CvodePlant when the plants library is available (SOFTMPC_TEST_WITH_CVODE), else a
/// fixed-step RK4 integration of the same model ForwardDynamics (1 ms steps) with the same valve
/// model (first-order lag after a dead time). Both are "model-matched" to `model`.
std::unique_ptr<Plant> MakeTestPlant(const ArmModel& model, const PlantSpec& spec);

/// Fixed-step RK4 plant (q, q̇, chamber pressures p), valves: ṗ = (c(t − dead) − p)/τ.
class Rk4Plant final : public Plant {
 public:
  Rk4Plant(const ArmModel& model, const PlantSpec& spec, double step_s = 1e-3);
  void Reset(const PlantState& initial) override;
  PlantState RestState(const Eigen::Ref<const Eigen::VectorXd>& q,
                       const Eigen::Ref<const Eigen::VectorXd>& p) const override;
  StepStatus Step(double dt, const Eigen::Ref<const Eigen::VectorXd>& chamber_pressures) override;
  const Measurement& Measure() override;
  PlantState state() const override;
  double time() const override { return time_; }
  int num_segments() const override { return model_.num_segments(); }
  const std::vector<Contact>& contacts() const override { return contacts_; }
  std::string name() const override { return "rk4"; }

 private:
  void Derivative(const Eigen::VectorXd& y, const Eigen::VectorXd& command, Eigen::VectorXd* dy);
  ArmModel model_;
  ArmData data_;
  PlantSpec spec_;
  double step_s_;
  double time_ = 0;
  Eigen::VectorXd y_, u_, ddq_, empty_;
  std::vector<std::pair<double, Eigen::VectorXd>> history_;  // (time applied, command)
  Measurement measurement_;
  std::vector<Contact> contacts_;
};

struct LoopOptions {
  std::function<Eigen::Vector3d(double)> reference;
  double duration_s = 10;
  /// Error metrics over t ≥ metrics_from_s.
  double metrics_from_s = 0;
  /// Start at rest in static equilibrium at the reference's start (else straight at q = 0).
  bool start_on_reference = true;
  PlantSpec plant;
  /// Rate limit the applied command must respect (Pa per step; ≤ 0: not checked).
  double du_max_pa = 0;
  /// Modifies the observation before the controller sees it (fault injection).
  std::function<void(int step, Observation*)> corrupt;
  /// Called after every Compute.
  std::function<void(int step, const Controller&, const Observation&, const Command&)> check;
  std::vector<Eigen::Vector3d> obstacles;  ///< sphere centres for the clearance metric
  /// Observations from the plants' StateEstimator on the mocap frames instead of the true state
  /// (needs HaveCvodePlant()).
  bool estimator = false;
  /// The plant's arm when it differs from the controller's (model mismatch); nullptr: the
  /// controller's. The start is the plant's own static equilibrium at the reference.
  const ArmModel* plant_arm = nullptr;
  /// Constant external force on the tip (N, world; plants that support it).
  Eigen::Vector3d tip_force = Eigen::Vector3d::Zero();
  /// Call Controller::Prepare between steps with the next preview, as the runner does.
  bool prepare = true;
};

struct LoopResult {
  double rmse_m = 0, max_error_m = 0, final_error_m = 0;
  /// Tip path length over the reference's path length over t ≥ metrics_from_s (NaN if the
  /// reference does not move): > 1 for a zig-zag or a limit cycle.
  double path_ratio = 0;
  double min_obstacle_distance_m = 1e9;
  int steps = 0;
  int inadmissible_commands = 0;   ///< non-finite, outside hexagon / [0, p_max], or rate
  long fallbacks = 0;
  std::vector<double> solve_times_s;    ///< Compute (measurement to command), per step
  std::vector<double> prepare_times_s;  ///< the Prepare after it (0: none)
  std::vector<Eigen::Vector3d> tips;
  double p50_solve_s() const;
  double max_solve_s() const;
};

LoopResult RunLoop(Controller& controller, const ArmModel& model, const LoopOptions& options);

/// The default circle of docs/design.md: centre (0, 0, −0.26) m, radius 0.1 m, period_s per turn.
std::function<Eigen::Vector3d(double)> Circle(double period_s = 10.0, double radius = 0.1,
                                              double z = -0.26);
/// The paper's unreachable square: corners (±side/2, ±side/2) at height z, counter-clockwise from
/// (+, +), period_s per turn (the defaults: 0.24 m at z = −0.24 m, 20 s).
std::function<Eigen::Vector3d(double)> Square(double period_s = 20.0, double side = 0.24,
                                              double z = -0.24);

}  // namespace softmpc::testing
