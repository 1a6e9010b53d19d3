// The per-run time series and its CSV file (log.csv), one row per control instant.
//
// CSV schema (header line names carry the units; nq = entries of q, nc = chambers):
//
//   time_s                         control instant t_k = k / rate (s)
//   ref_x_m, ref_y_m, ref_z_m      reference r(t_k), world frame (m)
//   tip_x_m, tip_y_m, tip_z_m      measured tip position at t_k, world frame (m)
//   q0_rad … q{nq-1}_rad           curvature state the controller observed (estimator output)
//   dq0_radps … dq{nq-1}_radps     its rate (rad/s)
//   p_cmd0_Pa … p_cmd{nc-1}_Pa     chamber pressures the controller commanded at t_k (Pa)
//   p_meas0_Pa … p_meas{nc-1}_Pa   chamber pressures measured at t_k (Pa)
//   solve_ms                       the controller's own solve time for this step (ms): its
//                                  Compute, measurement to command (rti with solver.split: the
//                                  feedback phase; the preparation between steps is not in it)
//   status                         solver status (solved, acceptable, iteration_limit,
//                                  time_limit, infeasible, numerical_failure, invalid_input,
//                                  not_run)
//   fallback                       1 if the controller applied its fallback command
//   deadline_miss                  1 if the compute-delay model dropped this command (the
//                                  previous one was held for the whole period)
//   contacts                       most simultaneous plant contacts during [t_k, t_k+1)
//
// Numbers are written in the shortest form that reads back to the same double, so a log is
// byte-identical whenever the run is.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace softmpc {

struct LogRow {
  double time_s = 0;
  Eigen::Vector3d ref = Eigen::Vector3d::Zero();
  Eigen::Vector3d tip = Eigen::Vector3d::Zero();
  Eigen::VectorXd q, dq;
  Eigen::VectorXd p_cmd, p_meas;
  double solve_ms = 0;
  std::string status = "not_run";
  bool fallback = false;
  bool deadline_miss = false;
  int contacts = 0;
};

struct RunLog {
  int nq = 0;
  int num_chambers = 0;
  std::vector<LogRow> rows;
};

std::vector<std::string> LogColumns(int nq, int num_chambers);
/// The whole CSV text.
std::string FormatLogCsv(const RunLog& log);
/// Parses a log.csv; throws std::runtime_error naming the file, line and column on bad input.
RunLog ParseLogCsv(const std::string& text, const std::string& source);
RunLog ReadLogCsv(const std::string& file);

}  // namespace softmpc
