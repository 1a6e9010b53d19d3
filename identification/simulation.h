// Open-loop simulation of the full nonlinear arm model along a log, and the multi-step
// prediction error used to compare identified against nominal parameters.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "identification/log.h"
#include "identification/smoothing.h"
#include "model/arm_data.h"
#include "model/arm_model.h"
#include "model/residual_model.h"

namespace softmpc {

/// The chamber pressures (N×nc, Pa) the arm felt during a log: the measured ones if logged,
/// else the commanded ones through the arm's valve model (lag τ plus dead time per chamber,
/// SimulateValve, restarted on every contiguous piece). Throws std::invalid_argument if the
/// log has neither or its chamber count differs from the arm's.
Eigen::MatrixXd ActualChamberPressures(const TimeSeriesLog& log, const ArmParams& arm);

struct SimulationOptions {
  double max_step_s = 0.004;  ///< RK4 step; sample intervals are split into equal sub-steps
  bool IsValid(std::string* why) const;
};

/// A generalised force d(t) (N m per curvature coordinate) added to the arm's dynamics. Called at
/// every RK4 stage with non-decreasing t (so a process that only moves forward, such as
/// common/coloured_noise.h, can serve it); writes d (size nq).
using GeneralisedForce = std::function<void(double t, Eigen::VectorXd* d)>;

/// Integrates B q̈ + c + g + K q + D q̇ = A_p p + d (ForwardDynamics, classic RK4) from (q0, dq0)
/// at time[begin] over the samples [begin, end), the chamber pressures linearly interpolated
/// between samples, d = force(t) if a force is given, else 0. Writes q and q̇ at each sample
/// ((end − begin)×nq). With a residual, d also gains r(q, q̇, u) at every stage (u = C p, the
/// pseudo-pressures). Returns false if the state became non-finite.
bool SimulateArm(const ArmModel& model, ArmData& data, const Eigen::Ref<const Eigen::VectorXd>& time,
                 const Eigen::Ref<const Eigen::MatrixXd>& pressures, int begin, int end,
                 const Eigen::Ref<const Eigen::VectorXd>& q0,
                 const Eigen::Ref<const Eigen::VectorXd>& dq0, const SimulationOptions& options,
                 Eigen::MatrixXd* q, Eigen::MatrixXd* dq, const GeneralisedForce& force = {},
                 const ResidualModel* residual = nullptr);

struct PredictionOptions {
  double horizon_s = 0.5;     ///< length of each open-loop prediction
  double stride_s = 0.25;     ///< spacing of prediction start times
  double max_gap_s = 0.2;     ///< no prediction spans a longer sample interval
  SmoothingOptions smoothing; ///< initial state (q, q̇) from smoothed q
  bool use_logged_dq = false; ///< initial q̇ from the log instead (see ArmFitOptions)
  /// A window whose prediction leaves |q| ≤ this (rad, per coordinate) anywhere counts as
  /// diverged (not scored), as a non-finite one does: far beyond any bend an arm can make.
  double diverged_q_rad = 100;
  SimulationOptions simulation;
  /// Called every 200 windows with a line ("prediction: 400 windows"), for progress lines.
  std::function<void(const std::string&)> progress;
  bool IsValid(std::string* why) const;
};

struct PredictionError {
  double rmse_rad = 0;   ///< RMS over all predicted samples and coordinates of q_pred − q_meas
  int windows = 0;
  int samples = 0;            ///< predicted values scored (samples × nq)
  int diverged = 0;      ///< windows whose simulation blew up (not counted in the RMSE)
};

/// Multi-step (simulation) prediction error of `model` on the logs: from the smoothed state at
/// each start time, simulate open loop over horizon_s with the actual chamber pressures of the
/// log (ActualChamberPressures with the model's own valves) and compare with logged q.
/// Cost: linear in the logged time (horizon_s / stride_s seconds simulated per second of log,
/// in RK4 steps of simulation.max_step_s, four Dynamics each).
PredictionError MultiStepPredictionError(const ArmModel& model,
                                         const std::vector<TimeSeriesLog>& logs,
                                         const PredictionOptions& options = {});
/// The same with a learned residual added to the arm's dynamics (null: none).
PredictionError MultiStepPredictionError(const ArmModel& model, const ResidualModel* residual,
                                         const std::vector<TimeSeriesLog>& logs,
                                         const PredictionOptions& options = {});

}  // namespace softmpc
