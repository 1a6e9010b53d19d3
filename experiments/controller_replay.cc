#include "experiments/controller_replay.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace softmpc {

bool ControllerReplayOptions::IsValid(std::string* why) const { return smoothing.IsValid(why); }

double Correlation(const Eigen::Ref<const Eigen::VectorXd>& a,
                   const Eigen::Ref<const Eigen::VectorXd>& b) {
  if (a.size() != b.size() || a.size() < 2) return std::nan("");
  const Eigen::ArrayXd da = a.array() - a.mean(), db = b.array() - b.mean();
  const double saa = (da * da).sum(), sbb = (db * db).sum();
  if (!(saa > 0) || !(sbb > 0)) return std::nan("");
  return (da * db).sum() / std::sqrt(saa * sbb);
}

ControllerReplayResult ReplayController(const TimeSeriesLog& log, Controller& controller,
                                        const Reference& reference,
                                        const ControllerReplayOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("controller replay: " + why);
  const int n = static_cast<int>(log.time.size());
  if (log.q.rows() != n || log.q.cols() == 0)
    throw std::invalid_argument(log.source + ": the controller replay needs the logged q");
  if (log.p_cmd.rows() != n || log.p_cmd.cols() == 0)
    throw std::invalid_argument(log.source + ": the controller replay needs the commanded pressures");
  if (n < 3) throw std::invalid_argument(log.source + ": the controller replay needs 3 rows or more");
  const int nc = static_cast<int>(log.p_cmd.cols());
  const bool measured = log.p_meas.rows() == n && log.p_meas.cols() == nc;
  const SmoothedSignal smooth = SmoothDerivatives(log.time, log.q, options.smoothing);

  ControllerReplayResult r;
  r.time = log.time;
  r.logged = log.p_cmd;
  r.replica.resize(n, nc);
  const double T = controller.period();
  ReferencePreview preview;
  preview.points.resize(controller.preview_steps() + 1);
  auto fill = [&](double t) {
    for (std::size_t j = 0; j < preview.points.size(); ++j)
      preview.points[j] = reference.At(t + static_cast<double>(j) * T);
  };
  for (int k = 0; k < n; ++k) {
    Observation obs;
    obs.time_s = log.time[k];
    obs.q = log.q.row(k).transpose();
    obs.dq = smooth.d1.row(k).transpose();
    if (measured) {
      obs.chamber_pressures = log.p_meas.row(k).transpose();
    } else {
      obs.chamber_pressures = log.p_cmd.row(k > 0 ? k - 1 : 0).transpose();
    }
    if (k == 0) controller.Reset(obs);
    fill(obs.time_s);
    const Command& u = controller.Compute(obs, preview);
    if (u.chamber_pressures.size() != nc)
      throw std::invalid_argument(log.source + ": the log has " + std::to_string(nc) +
                                  " chambers, the controller commands " +
                                  std::to_string(u.chamber_pressures.size()));
    r.replica.row(k) = u.chamber_pressures.transpose();
    if (controller.stats().fallback) ++r.fallbacks;
    if (k + 1 < n) {
      fill(log.time[k + 1]);
      controller.Prepare(preview);
    }
  }
  const Eigen::MatrixXd diff = r.replica - r.logged;
  r.rms_difference_pa = (diff.array().square().colwise().mean()).sqrt().transpose();
  r.rms_difference_all_pa = std::sqrt(diff.array().square().mean());
  r.rms_logged_pa = std::sqrt(r.logged.array().square().mean());
  r.correlation.resize(nc);
  for (int j = 0; j < nc; ++j) r.correlation[j] = Correlation(r.replica.col(j), r.logged.col(j));
  const int per_segment = 3, segments = nc / per_segment;
  r.segment_alike_logged.resize((segments - 1) * per_segment);
  r.segment_alike_replica.resize((segments - 1) * per_segment);
  for (int s = 1; s < segments; ++s) {
    for (int j = 0; j < per_segment; ++j) {
      const int e = (s - 1) * per_segment + j, c = s * per_segment + j;
      r.segment_alike_logged[e] = Correlation(r.logged.col(c), r.logged.col(j));
      r.segment_alike_replica[e] = Correlation(r.replica.col(c), r.replica.col(j));
    }
  }
  return r;
}

}  // namespace softmpc
