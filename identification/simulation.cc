#include "identification/simulation.h"

#include <fmt/core.h>

#include <cmath>
#include <stdexcept>

#include "identification/pressure_fit.h"
#include "model/actuation.h"
#include "model/dynamics.h"

namespace softmpc {

Eigen::MatrixXd ActualChamberPressures(const TimeSeriesLog& log, const ArmParams& arm) {
  const int nc = static_cast<int>(3 * arm.segments.size());
  if (log.num_chambers() != nc)
    throw std::invalid_argument(fmt::format("{}: {} chamber pressure columns, the arm has {}",
                                            log.source, log.num_chambers(), nc));
  if (log.has_p_meas()) return log.p_meas;
  if (!log.has_p_cmd())
    throw std::invalid_argument(log.source + ": no chamber pressures logged");
  Eigen::MatrixXd p(log.size(), nc);
  for (auto [b, e] : log.ContiguousPieces()) {
    for (int c = 0; c < nc; ++c) {
      p.col(c).segment(b, e - b) =
          SimulateValve(log.time.segment(b, e - b), log.p_cmd.col(c).segment(b, e - b),
                        log.p_cmd(b, c), arm.valves[c].tau_s, arm.valves[c].dead_time_s);
    }
  }
  return p;
}

bool SimulationOptions::IsValid(std::string* why) const {
  if (!(max_step_s > 0)) return *why = "max_step_s must be > 0", false;
  return true;
}

bool PredictionOptions::IsValid(std::string* why) const {
  if (!(horizon_s > 0)) return *why = "horizon_s must be > 0", false;
  if (!(stride_s > 0)) return *why = "stride_s must be > 0", false;
  if (!(max_gap_s >= 0)) return *why = "max_gap_s must be >= 0", false;
  if (!(diverged_q_rad > 0)) return *why = "diverged_q_rad must be > 0", false;
  return smoothing.IsValid(why) && simulation.IsValid(why);
}

bool SimulateArm(const ArmModel& model, ArmData& data, const Eigen::Ref<const Eigen::VectorXd>& time,
                 const Eigen::Ref<const Eigen::MatrixXd>& pressures, int begin, int end,
                 const Eigen::Ref<const Eigen::VectorXd>& q0,
                 const Eigen::Ref<const Eigen::VectorXd>& dq0, const SimulationOptions& options,
                 Eigen::MatrixXd* q_out, Eigen::MatrixXd* dq_out, const GeneralisedForce& force,
                 const ResidualModel* residual) {
  if (residual && (residual->nq() != model.nq() || residual->nu() != model.nu()))
    throw std::invalid_argument(fmt::format(
        "SimulateArm: the residual is for nq = {}, nu = {}; the arm has nq = {}, nu = {}",
        residual->nq(), residual->nu(), model.nq(), model.nu()));
  const int nq = model.nq();
  const int n = end - begin;
  q_out->resize(n, nq);
  dq_out->resize(n, nq);
  Eigen::VectorXd q = q0, dq = dq0, p(model.num_chambers()), u(model.nu());
  Eigen::VectorXd k1q(nq), k1v(nq), k2q(nq), k2v(nq), k3q(nq), k3v(nq), k4q(nq), k4v(nq),
      qs(nq), vs(nq);
  const Eigen::VectorXd none;
  Eigen::VectorXd d = Eigen::VectorXd::Zero(force || residual ? nq : 0);
  Eigen::VectorXd r(residual ? nq : 0);
  ResidualWorkspace rws = residual ? residual->MakeWorkspace() : ResidualWorkspace{};
  auto accel = [&](double t, const Eigen::VectorXd& qq, const Eigen::VectorXd& vv,
                   Eigen::VectorXd& a, int k) {
    const double w = (t - time[k]) / (time[k + 1] - time[k]);
    p = (1 - w) * pressures.row(k).transpose() + w * pressures.row(k + 1).transpose();
    ChamberToPseudo(model, p, u);
    Dynamics(model, data, qq, vv);
    if (force || residual) {
      if (force)
        force(t, &d);
      else
        d.setZero();
      if (residual) {
        residual->Evaluate(qq, vv, u, rws, r);
        d += r;
      }
      ForwardDynamics(model, data, qq, vv, u, d, a);
    } else {
      ForwardDynamics(model, data, qq, vv, u, none, a);
    }
  };
  q_out->row(0) = q.transpose();
  dq_out->row(0) = dq.transpose();
  for (int k = begin; k + 1 < end; ++k) {
    const double span = time[k + 1] - time[k];
    const int steps = std::max(1, static_cast<int>(std::ceil(span / options.max_step_s - 1e-9)));
    const double h = span / steps;
    for (int s = 0; s < steps; ++s) {
      const double t = time[k] + s * h;
      k1q = dq;
      accel(t, q, dq, k1v, k);
      qs = q + 0.5 * h * k1q, vs = dq + 0.5 * h * k1v;
      k2q = vs;
      accel(t + 0.5 * h, qs, vs, k2v, k);
      qs = q + 0.5 * h * k2q, vs = dq + 0.5 * h * k2v;
      k3q = vs;
      accel(t + 0.5 * h, qs, vs, k3v, k);
      qs = q + h * k3q, vs = dq + h * k3v;
      k4q = vs;
      accel(t + h, qs, vs, k4v, k);
      q += h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q);
      dq += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    }
    if (!q.allFinite() || !dq.allFinite()) return false;
    q_out->row(k + 1 - begin) = q.transpose();
    dq_out->row(k + 1 - begin) = dq.transpose();
  }
  return true;
}

PredictionError MultiStepPredictionError(const ArmModel& model,
                                         const std::vector<TimeSeriesLog>& logs,
                                         const PredictionOptions& options) {
  return MultiStepPredictionError(model, nullptr, logs, options);
}

PredictionError MultiStepPredictionError(const ArmModel& model, const ResidualModel* residual,
                                         const std::vector<TimeSeriesLog>& logs,
                                         const PredictionOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("PredictionOptions: " + why);
  PredictionError result;
  ArmData data = model.MakeData();
  double ss = 0;
  for (const auto& log : logs) {
    if (!log.has_q()) throw std::invalid_argument(log.source + ": prediction needs logged q");
    if (log.q.cols() != model.nq())
      throw std::invalid_argument(fmt::format("{}: {} q columns, the arm has nq = {}",
                                              log.source, log.q.cols(), model.nq()));
    Eigen::MatrixXd p = ActualChamberPressures(log, model.params());
    for (auto [b, e] : log.ContiguousPieces(options.max_gap_s)) {
      if (e - b < options.smoothing.degree + 2) continue;
      SmoothedSignal s = SmoothDerivatives(log.time.segment(b, e - b), log.q.middleRows(b, e - b),
                                           options.smoothing);
      double next_start = log.time[b];
      for (int k0 = b; k0 < e; ++k0) {
        if (log.time[k0] + 1e-12 < next_start) continue;
        next_start = log.time[k0] + options.stride_s;
        int k1 = k0 + 1;
        while (k1 < e && log.time[k1] - log.time[k0] <= options.horizon_s + 1e-12) ++k1;
        if (k1 - k0 < 2) continue;
        Eigen::VectorXd q0 = s.value.row(k0 - b).transpose();
        Eigen::VectorXd dq0 =
            log.has_dq() && options.use_logged_dq ? Eigen::VectorXd(log.dq.row(k0).transpose())
                         : Eigen::VectorXd(s.d1.row(k0 - b).transpose());
        Eigen::MatrixXd qp, dqp;
        ++result.windows;
        if (options.progress && result.windows % 200 == 0)
          options.progress(fmt::format("prediction: {} windows", result.windows));
        if (!SimulateArm(model, data, log.time, p, k0, k1, q0, dq0, options.simulation, &qp,
                         &dqp, {}, residual) ||
            !(qp.cwiseAbs().maxCoeff() <= options.diverged_q_rad)) {
          ++result.diverged;
          continue;
        }
        // The first sample is the (smoothed) initial state itself; score the predictions.
        ss += (qp.bottomRows(k1 - k0 - 1) - log.q.middleRows(k0 + 1, k1 - k0 - 1)).squaredNorm();
        result.samples += (k1 - k0 - 1) * model.nq();
      }
    }
  }
  result.rmse_rad = result.samples ? std::sqrt(ss / result.samples) : 0.0;
  return result;
}

}  // namespace softmpc
