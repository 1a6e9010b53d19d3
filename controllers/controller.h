// The controller lifecycle (MuJoCo MPC Planner style): configured and allocated once, then
// Compute(observation, reference preview) → command, plus stats; Prepare(next preview) between
// steps. An MPC step (Compute and Prepare) with the structured back-end (solver.type rti or sqp)
// allocates nothing after its first (tests/controllers/rti_closed_loop_test.cc); with Ipopt it
// does (Ipopt allocates). The
// quasi-static step allocates nothing after its first: its static-pressure solve runs in the
// controller's StaticsWorkspace (model/statics.h; tests/controllers/allocation_test.cc).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <string>
#include <vector>

#include "optimal_control/reference_preview.h"
#include "optimal_control/solve_status.h"

namespace softmpc {

/// What the controller sees at a control instant: the estimated state and measured pressures.
struct Observation {
  double time_s = 0;
  Eigen::VectorXd q, dq;               ///< estimated curvature state (model layout)
  Eigen::VectorXd chamber_pressures;   ///< measured (Pa), 3 per segment
  /// Measured tip position (world, m), e.g. the motion-capture tip frame; NaN where none is
  /// measured (controllers that need it then use the forward kinematics of q).
  Eigen::Vector3d tip = Eigen::Vector3d::Constant(NAN);
};

/// The applied command. Always finite, inside [0, p_max] per chamber, inside the hexagons,
/// and within the rate limit of the previous command.
struct Command {
  Eigen::VectorXd pseudo_pressures;    ///< u (Pa), 2 per segment
  Eigen::VectorXd chamber_pressures;   ///< p (Pa), 3 per segment
};

struct ControllerStats {
  SolveStatus status = SolveStatus::kNotRun;
  int iterations = 0;
  double solve_time_s = 0;          ///< whole Compute(): measurement to command
  /// The last Prepare() (0 if it did nothing): the part of the step done between steps.
  double prepare_time_s = 0;
  double model_time_s = 0;          ///< model update
  double discretize_time_s = 0;
  double dare_time_s = 0;
  double solver_time_s = 0;
  bool fallback = false;            ///< this step used the fallback command
  long fallback_count = 0;          ///< since Reset()
  int active_constraints = 0;
  bool saturated = false;           ///< the applied command was clipped into its limits
};

class Controller {
 public:
  virtual ~Controller() = default;
  virtual void Reset(const Observation& first) = 0;
  virtual const Command& Compute(const Observation& now, const ReferencePreview& ref) = 0;
  /// Called between steps, after the command of Compute has been sent and before the next
  /// measurement, with the preview the next Compute will get: work that needs no measurement
  /// can be done here (real-time iteration's preparation phase), so that Compute, the latency
  /// from measurement to command, is shorter. Optional for callers: a Compute that was not
  /// prepared does all of it. Default: nothing.
  virtual void Prepare(const ReferencePreview& next) { (void)next; }
  virtual const ControllerStats& stats() const = 0;
  virtual double period() const = 0;   ///< control period (s)
  virtual int horizon() const = 0;     ///< N (0 for controllers without a horizon)
  /// The preview steps Compute reads: points[0..preview_steps()] (default the horizon; the
  /// task-space feedback controllers read 2, for the reference's velocity and acceleration).
  virtual int preview_steps() const { return horizon(); }
  virtual std::string name() const = 0;
  /// The optimisation back-end the controller solves with ("ipopt", "rti", "sqp"), or "none".
  virtual std::string solver() const { return "none"; }
};

}  // namespace softmpc
