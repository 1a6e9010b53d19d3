#include "identification/twin_fit.h"

#include <ceres/ceres.h>
#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>

#include <fmt/format.h>

#include "common/coloured_noise.h"
#include "model/kinematics.h"
#include "model/residual_model.h"
#include "identification/internal/solver_log.h"
#include "identification/pressure_fit.h"

namespace softmpc {

namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}


// The valve model on one piece: lead (exact low-pass update per sample interval, v held over
// it), clamp, then the delayed first-order lag evaluated exactly at the delayed time.
template <typename T, typename Out>
void ValveResponseOutput(const Eigen::Ref<const Eigen::VectorXd>& t,
                         const Eigen::Ref<const Eigen::VectorXd>& c, const T& tau, const T& dead,
                         const T& k, const T& tau_o, const T& gain, double sat, const T& y0,
                         Out&& out) {
  using std::exp;
  const int n = static_cast<int>(t.size());
  std::vector<T> v(n);
  T f = T(c[0]);
  for (int j = 0; j < n; ++j) {
    T d = gain * (c[j] + k * (c[j] - f));
    if (d < T(0)) d = T(0);
    if (d > T(sat)) d = T(sat);
    v[j] = d;
    if (j + 1 < n) f = c[j] + (f - c[j]) * exp(-(t[j + 1] - t[j]) / tau_o);
  }
  T x = y0;
  int j = 0;
  for (int m = 0; m < n; ++m) {
    T s = T(t[m]) - dead;
    if (s <= T(t[0])) {
      out(m, y0);
      continue;
    }
    while (j + 1 < n && T(t[j + 1]) <= s) {
      x = v[j] + (x - v[j]) * exp(-(t[j + 1] - t[j]) / tau);
      ++j;
    }
    out(m, v[j] + (x - v[j]) * exp(-(s - t[j]) / tau));
  }
}

struct Piece {
  Eigen::VectorXd t, c, y;
};

struct ValveResponseResidual {
  ValveResponseResidual(const Piece* p, double delta, double sat) : p(p), delta(delta), sat(sat) {}
  template <typename T>
  bool operator()(const T* log_tau, const T* dead, const T* k, const T* log_tau_o, const T* gain,
                  T* r) const {
    using std::exp;
    ValveResponseOutput(p->t, p->c, exp(log_tau[0]), dead[0], k[0], exp(log_tau_o[0]), gain[0],
                        sat, T(p->y[0]), [&](int m, const T& y) {
                          r[m] = HuberResidual(y - p->y[m], delta);
                        });
    return true;
  }
  const Piece* p;
  double delta, sat;
};

// Masks of the samples within transient_s after a rising / falling step of the command.
void StepMasks(const Piece& p, const TwinValveFitOptions& o, std::vector<char>* rise,
               std::vector<char>* fall) {
  const int n = static_cast<int>(p.t.size());
  rise->assign(n, 0);
  fall->assign(n, 0);
  for (int k = 1; k < n; ++k) {
    const double dc = p.c[k] - p.c[k - 1];
    if (std::abs(dc) <= o.min_step_pa) continue;
    for (int m = k; m < n && p.t[m] - p.t[k] < o.transient_s; ++m) (dc > 0 ? *rise : *fall)[m] = 1;
  }
}

}  // namespace

Eigen::VectorXd SimulateValveResponse(const Eigen::Ref<const Eigen::VectorXd>& time,
                                      const Eigen::Ref<const Eigen::VectorXd>& command, double y0,
                                      const ValveResponse& v) {
  Eigen::VectorXd y(time.size());
  ValveResponseOutput(time, command, v.tau_s, v.dead_time_s, v.overshoot, v.overshoot_time_s,
                      v.gain, v.saturation_pa, y0, [&](int m, double o) { y[m] = o; });
  return y;
}

bool TwinValveFitOptions::IsValid(std::string* why) const {
  if (!(huber_delta_pa > 0)) return *why = "huber_delta_pa must be > 0", false;
  if (!(max_dead_time_s >= 0)) return *why = "max_dead_time_s must be >= 0", false;
  if (!(max_overshoot > 0)) return *why = "max_overshoot must be > 0", false;
  if (!(min_overshoot_time_s > 0 && max_overshoot_time_s > min_overshoot_time_s))
    return *why = "need 0 < min_overshoot_time_s < max_overshoot_time_s", false;
  if (!(transient_s > 0)) return *why = "transient_s must be > 0", false;
  if (max_iterations < 1) return *why = "max_iterations must be >= 1", false;
  return true;
}

TwinValveFit FitTwinValves(const std::vector<TimeSeriesLog>& logs, double saturation_pa,
                           const TwinValveFitOptions& o) {
  SilenceSolverLogging();
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument("TwinValveFitOptions: " + why);
  if (!(saturation_pa > 0)) throw std::invalid_argument("FitTwinValves: saturation_pa must be > 0");
  PressureFitOptions po;
  po.huber_delta_pa = o.huber_delta_pa;
  po.max_dead_time_s = o.max_dead_time_s;
  po.min_excitation_pa = o.min_step_pa;
  const PressureFitResult base = FitPressureDynamics(logs, po);  // checks the logs
  const int nc = logs.front().num_chambers();
  TwinValveFit result;
  for (int ch = 0; ch < nc; ++ch) {
    TwinChamberValveFit fit;
    fit.chamber = ch;
    const ChamberPressureFit& b = base.chambers[ch];
    fit.excited = b.excited;
    fit.valve.saturation_pa = saturation_pa;
    std::vector<Piece> pieces;
    for (const auto& log : logs) {
      fit.max_measured_pa = std::max(fit.max_measured_pa, log.p_meas.col(ch).maxCoeff());
      for (auto [pb, pe] : log.ContiguousPieces()) {
        if (pe - pb < 3) continue;
        pieces.push_back({log.time.segment(pb, pe - pb), log.p_cmd.col(ch).segment(pb, pe - pb),
                          log.p_meas.col(ch).segment(pb, pe - pb)});
      }
    }
    fit.saturation_reached = fit.max_measured_pa >= 0.98 * saturation_pa;
    if (!fit.excited) {
      fit.message = b.message;
      result.chambers.push_back(fit);
      continue;
    }
    fit.fopdt_tau_s = b.tau_s;
    fit.fopdt_dead_time_s = b.dead_time_s;
    fit.fopdt_gain = b.gain;
    // Start from the first-order fit; a small scan of the lead (k = 0 has no gradient in τ_o).
    double best = std::numeric_limits<double>::infinity();
    double k0 = 0, tau_o0 = 0.05;
    for (double k : {0.0, 0.1, 0.3, 0.6}) {
      for (double to : {0.01, 0.03, 0.1, 0.3}) {
        double c = 0;
        for (const auto& p : pieces)
          ValveResponseOutput(p.t, p.c, b.tau_s, b.dead_time_s, k, to, b.gain, saturation_pa,
                              p.y[0], [&](int m, double y) {
                                double r = HuberResidual(y - p.y[m], o.huber_delta_pa);
                                c += r * r;
                              });
        if (c < best) best = c, k0 = k, tau_o0 = to;
      }
    }
    double log_tau = std::log(b.tau_s), dead = b.dead_time_s, k = std::max(k0, 0.02),
           log_tau_o = std::log(tau_o0), gain = b.gain;
    ceres::Problem problem;
    for (const auto& p : pieces) {
      auto* cost =
          new ceres::AutoDiffCostFunction<ValveResponseResidual, ceres::DYNAMIC, 1, 1, 1, 1, 1>(
              new ValveResponseResidual(&p, o.huber_delta_pa, saturation_pa),
              static_cast<int>(p.t.size()));
      problem.AddResidualBlock(cost, nullptr, &log_tau, &dead, &k, &log_tau_o, &gain);
    }
    problem.SetParameterLowerBound(&dead, 0, 0.0);
    problem.SetParameterUpperBound(&dead, 0, std::max(o.max_dead_time_s, 1e-9));
    problem.SetParameterLowerBound(&k, 0, 0.0);
    problem.SetParameterUpperBound(&k, 0, o.max_overshoot);
    problem.SetParameterLowerBound(&log_tau_o, 0, std::log(o.min_overshoot_time_s));
    problem.SetParameterUpperBound(&log_tau_o, 0, std::log(o.max_overshoot_time_s));
    ceres::Solver::Options so;
    so.max_num_iterations = o.max_iterations;
    so.linear_solver_type = ceres::DENSE_QR;
    so.function_tolerance = 1e-12;
    so.parameter_tolerance = 1e-12;
    so.gradient_tolerance = 1e-14;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    fit.converged =
        summary.IsSolutionUsable() && summary.termination_type != ceres::NO_CONVERGENCE;
    fit.message = DescribeSolve(summary);
    fit.valve = {std::exp(log_tau), dead, k, std::exp(log_tau_o), gain, saturation_pa};
    // RMS on rises, falls and all samples, of both models.
    double sr[2] = {0, 0}, sf[2] = {0, 0}, sa[2] = {0, 0};
    for (const auto& p : pieces) {
      std::vector<char> rise, fall;
      StepMasks(p, o, &rise, &fall);
      const Eigen::VectorXd y[2] = {
          SimulateValve(p.t, p.c, p.y[0], b.tau_s, b.dead_time_s, b.gain),
          SimulateValveResponse(p.t, p.c, p.y[0], fit.valve)};
      for (int m = 0; m < p.t.size(); ++m) {
        for (int i = 0; i < 2; ++i) {
          const double r2 = (y[i][m] - p.y[m]) * (y[i][m] - p.y[m]);
          sa[i] += r2;
          if (rise[m]) sr[i] += r2;
          if (fall[m]) sf[i] += r2;
        }
        fit.samples += 1;
        fit.rise_samples += rise[m];
        fit.fall_samples += fall[m];
      }
    }
    auto rms = [](double s, int n) { return n ? std::sqrt(s / n) : 0.0; };
    fit.fopdt_rise_rms_pa = rms(sr[0], fit.rise_samples);
    fit.fopdt_fall_rms_pa = rms(sf[0], fit.fall_samples);
    fit.fopdt_rms_pa = rms(sa[0], fit.samples);
    fit.rise_rms_pa = rms(sr[1], fit.rise_samples);
    fit.fall_rms_pa = rms(sf[1], fit.fall_samples);
    fit.rms_pa = rms(sa[1], fit.samples);
    result.chambers.push_back(fit);
  }
  return result;
}

std::string TwinValveFit::Report() const {
  std::string s = fmt::format(
      "{:>7} {:>7} {:>7} {:>6} {:>7} {:>6} | RMS Pa (lag+dead time -> twin): {:>15} {:>15} "
      "{:>15}\n",
      "chamber", "tau_s", "dead_s", "k", "tau_o_s", "gain", "rises", "falls", "all");
  for (const auto& c : chambers) {
    if (!c.excited) {
      s += fmt::format("{:>7} not excited: {}\n", c.chamber, c.message);
      continue;
    }
    s += fmt::format(
        "{:>7} {:>7.4f} {:>7.4f} {:>6.3f} {:>7.4f} {:>6.3f} | {:>31} {:>6.0f} -> {:>5.0f} {:>6.0f} "
        "-> {:>5.0f} {:>6.0f} -> {:>5.0f}{}\n",
        c.chamber, c.valve.tau_s, c.valve.dead_time_s, c.valve.overshoot,
        c.valve.overshoot_time_s, c.valve.gain, "", c.fopdt_rise_rms_pa, c.rise_rms_pa,
        c.fopdt_fall_rms_pa, c.fall_rms_pa, c.fopdt_rms_pa, c.rms_pa,
        c.converged ? "" : "  (not converged)");
  }
  bool reached = false;
  double highest = 0, sat = 0;
  for (const auto& c : chambers) {
    reached = reached || c.saturation_reached;
    highest = std::max(highest, c.max_measured_pa);
    sat = c.valve.saturation_pa;
  }
  s += reached ? fmt::format("saturation: the log reaches {:.0f} Pa (>= 98 % of {:.0f} Pa); kept "
                             "at {:.0f} Pa (not fitted)\n",
                             highest, sat, sat)
               : fmt::format("saturation: not identifiable (the log's highest measured pressure "
                             "{:.0f} Pa stays below the limit); kept at the arm's p_max {:.0f} Pa\n",
                             highest, sat);
  return s;
}

// ---------------------------------------------------------------------------------------------

QNoiseEstimate EstimateQNoise(const std::vector<TimeSeriesLog>& logs,
                              const SmoothingOptions& smoothing, double max_gap_s) {
  if (logs.empty() || !logs.front().has_q())
    throw std::invalid_argument("EstimateQNoise: needs logs with q");
  const int nq = static_cast<int>(logs.front().q.cols());
  Eigen::VectorXd ss = Eigen::VectorXd::Zero(nq);
  double factor_sum = 0;
  long n = 0;
  for (const auto& log : logs) {
    if (!log.has_q() || log.q.cols() != nq)
      throw std::invalid_argument(log.source + ": q missing or of another size");
    // Chunks of at most kChunk samples, each smoothed on its own (the hat matrix is m×m).
    constexpr int kChunk = 200;
    std::vector<std::pair<int, int>> chunks;
    for (auto [pb, pe] : log.ContiguousPieces(max_gap_s)) {
      const int parts = std::max(1, (pe - pb) / kChunk);
      for (int i = 0; i < parts; ++i)
        chunks.emplace_back(pb + (pe - pb) * i / parts, pb + (pe - pb) * (i + 1) / parts);
    }
    for (auto [b, e] : chunks) {
      const int m = e - b;
      if (m < 2 * smoothing.min_half_samples + 2 || m < smoothing.degree + 2) continue;
      const Eigen::VectorXd t = log.time.segment(b, m);
      // The hat matrix S (smoothed unit impulses: column j is S e_j).
      const Eigen::MatrixXd S =
          SmoothDerivatives(t, Eigen::MatrixXd::Identity(m, m), smoothing).value;
      const Eigen::MatrixXd r = log.q.middleRows(b, m) - S * log.q.middleRows(b, m);
      ss += r.colwise().squaredNorm().transpose();
      factor_sum += (Eigen::MatrixXd::Identity(m, m) - S).rowwise().squaredNorm().sum();
      n += m;
    }
  }
  QNoiseEstimate est;
  est.samples = n;
  if (n == 0 || factor_sum <= 0) throw std::invalid_argument("EstimateQNoise: no usable pieces");
  est.variance_factor = factor_sum / n;
  est.raw_rms_rad = (ss / n).cwiseSqrt();
  est.sigma_rad = (ss / factor_sum).cwiseSqrt();
  return est;
}

DropoutEstimate EstimateDropouts(const std::vector<TimeSeriesLog>& logs, double gap_factor) {
  DropoutEstimate d;
  double repeat_time = 0;  // Σ repeated rows × the log's median interval
  for (const auto& log : logs) {
    if (!log.has_q() || log.size() < 3)
      throw std::invalid_argument(log.source + ": dropouts need q and 3 rows");
    const int n = log.size();
    std::vector<double> dt(n - 1);
    for (int k = 0; k + 1 < n; ++k) dt[k] = log.time[k + 1] - log.time[k];
    const double med = Median(dt);
    d.log_time_s += log.time[n - 1] - log.time[0];
    bool in_run = false;
    for (int k = 1; k < n; ++k) {
      const bool rep = (log.q.row(k).array() == log.q.row(k - 1).array()).all();
      if (rep) {
        ++d.repeat_rows;
        repeat_time += med;
        if (!in_run) ++d.repeat_events;
      }
      in_run = rep;
      if (dt[k - 1] > gap_factor * med) {
        ++d.gap_events;
        d.gap_missing_s += dt[k - 1] - med;
      }
    }
  }
  if (d.log_time_s <= 0) throw std::invalid_argument("EstimateDropouts: logs have no duration");
  if (d.repeat_events > 0) {
    const double dt = repeat_time / d.repeat_rows;
    const double frac = static_cast<double>(d.repeat_events) / d.repeat_rows;
    // All runs one row long: the durations are below the interval; take half of it.
    d.mean_s = frac < 1 ? -dt / std::log(1 - frac) : 0.5 * dt;
    d.rate_hz = repeat_time / (d.mean_s * d.log_time_s);
    d.basis = fmt::format("{} runs of exactly repeated q ({} rows) in {:.1f} s of log",
                          d.repeat_events, d.repeat_rows, d.log_time_s);
  } else if (d.gap_events > 0) {
    d.rate_hz = d.gap_events / d.log_time_s;
    d.mean_s = d.gap_missing_s / d.gap_events;
    d.basis = fmt::format("no repeated q rows; {} timestamp gaps > {:g} x the median interval in "
                          "{:.1f} s of log (duration: gap - median)",
                          d.gap_events, gap_factor, d.log_time_s);
  } else {
    d.basis = fmt::format("no repeated q rows and no timestamp gaps in {:.1f} s of log",
                          d.log_time_s);
  }
  return d;
}

LatencyCurve FitLatency(const ArmModel& model, const std::vector<TimeSeriesLog>& logs,
                        const PredictionOptions& prediction, double max_latency_s,
                        double step_s) {
  if (!(max_latency_s >= 0 && step_s > 0))
    throw std::invalid_argument("FitLatency: need max_latency_s >= 0 and step_s > 0");
  LatencyCurve c;
  const int n = static_cast<int>(std::floor(max_latency_s / step_s + 1e-9)) + 1;
  std::vector<std::vector<double>> per_log(logs.size());
  for (int i = 0; i < n; ++i) {
    const double L = i * step_s;
    ArmParams p = model.params();
    for (auto& v : p.valves) v.dead_time_s += L;
    const ArmModel shifted = ArmModel::FromParams(p, "latency");
    double ss = 0;
    long samples = 0;
    for (size_t l = 0; l < logs.size(); ++l) {
      const PredictionError e = MultiStepPredictionError(shifted, {logs[l]}, prediction);
      per_log[l].push_back(e.rmse_rad);
      ss += e.rmse_rad * e.rmse_rad * e.samples;
      samples += e.samples;
    }
    c.latency_s.push_back(L);
    c.rmse_rad.push_back(samples ? std::sqrt(ss / samples) : 0.0);
  }
  const auto best = std::min_element(c.rmse_rad.begin(), c.rmse_rad.end());
  c.best_s = c.latency_s[best - c.rmse_rad.begin()];
  c.best_rmse_rad = *best;
  const double worst = *std::max_element(c.rmse_rad.begin(), c.rmse_rad.end());
  c.relative_range = *best > 0 ? (worst - *best) / *best : 0.0;
  double lo = max_latency_s, hi = 0;
  for (const auto& v : per_log) {
    const double b = c.latency_s[std::min_element(v.begin(), v.end()) - v.begin()];
    c.per_log_best_s.push_back(b);
    lo = std::min(lo, b);
    hi = std::max(hi, b);
  }
  c.flat = c.relative_range < 0.02 || (hi - lo) > 0.5 * max_latency_s;
  return c;
}

// ---------------------------------------------------------------------------------------------

bool DisturbanceFitOptions::IsValid(std::string* why) const {
  if (horizons_s.empty()) return *why = "horizons_s is empty", false;
  for (double h : horizons_s)
    if (!(h > 0)) return *why = "horizons must be > 0", false;
  if (!(stride_s > 0)) return *why = "stride_s must be > 0", false;
  if (!(step_s > 0)) return *why = "step_s must be > 0", false;
  if (seeds < 1 || verify_seeds < 1) return *why = "seeds must be >= 1", false;
  if (tau_grid_s.size() < 2) return *why = "tau_grid_s needs 2 values", false;
  for (size_t i = 0; i < tau_grid_s.size(); ++i)
    if (!(tau_grid_s[i] > 0) || (i && !(tau_grid_s[i] > tau_grid_s[i - 1])))
      return *why = "tau_grid_s must be positive and increasing", false;
  if (!(unit_std_nm > 0)) return *why = "unit_std_nm must be > 0", false;
  return smoothing.IsValid(why) && simulation.IsValid(why);
}

namespace {

struct Window {
  const TimeSeriesLog* log;
  const Eigen::MatrixXd* pressures;
  int k0 = 0, k1 = 0;                // simulate samples [k0, k1)
  std::vector<int> at;               // per horizon, the sample index (relative to k0)
  Eigen::VectorXd q0, dq0;
  Eigen::MatrixXd q_det;             // per horizon, the deterministic prediction (rows: horizons)
};

// The spread at the horizons (rows) of `noise` about the window's deterministic prediction.
bool Deviation(const ArmModel& model, ArmData& data, const Window& w,
               const SimulationOptions& sim, ColouredNoise* noise, Eigen::MatrixXd* dev) {
  const double t0 = w.log->time[w.k0];
  Eigen::MatrixXd q, dq;
  GeneralisedForce force = [&](double t, Eigen::VectorXd* d) {
    noise->AdvanceTo(std::max(0.0, t - t0));
    *d = noise->value();
  };
  if (!SimulateArm(model, data, w.log->time, *w.pressures, w.k0, w.k1, w.q0, w.dq0, sim, &q, &dq,
                   force))
    return false;
  dev->resize(w.at.size(), model.nq());
  for (size_t h = 0; h < w.at.size(); ++h) dev->row(h) = q.row(w.at[h]) - w.q_det.row(h);
  return true;
}

// log of the model's variance at (horizon h, coordinate i) from the per-channel tables.
struct VarianceModel {
  const std::vector<std::vector<Eigen::MatrixXd>>* g2;  // [channel][tau index] horizons × nq
  const std::vector<double>* log_tau;
  std::vector<int> channels;
  double Variance(int h, int i, const double* log_sigma, const double* log_tau_c) const {
    double v = 0;
    const int ng = static_cast<int>(log_tau->size());
    for (size_t c = 0; c < channels.size(); ++c) {
      const auto& tab = (*g2)[channels[c]];
      double lt = std::clamp(log_tau_c[c], log_tau->front(), log_tau->back());
      int g = 0;
      while (g + 2 < ng && lt > (*log_tau)[g + 1]) ++g;
      const double w = (lt - (*log_tau)[g]) / ((*log_tau)[g + 1] - (*log_tau)[g]);
      const double a = std::log(tab[g](h, i) + 1e-300), b = std::log(tab[g + 1](h, i) + 1e-300);
      v += std::exp(2 * log_sigma[c] + (1 - w) * a + w * b);
    }
    return v;
  }
};

struct CurveResidual {
  const VarianceModel* model;
  const Eigen::MatrixXd* log_target;  // horizons × nq, NaN: not scored
  bool operator()(double const* const* x, double* r) const {
    const int nc = static_cast<int>(model->channels.size());
    int m = 0;
    for (int h = 0; h < log_target->rows(); ++h)
      for (int i = 0; i < log_target->cols(); ++i, ++m) {
        const double t = (*log_target)(h, i);
        r[m] = std::isfinite(t)
                   ? 0.5 * std::log(model->Variance(h, i, x[0], x[0] + nc) + 1e-300) - t
                   : 0.0;
      }
    return true;
  }
};

}  // namespace

DisturbanceFit FitDisturbance(const ArmModel& model, const std::vector<TimeSeriesLog>& logs,
                              const Eigen::VectorXd& q_noise_rad,
                              const DisturbanceFitOptions& o) {
  SilenceSolverLogging();
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument("DisturbanceFitOptions: " + why);
  const int nq = model.nq(), nh = static_cast<int>(o.horizons_s.size());
  const double h_max = *std::max_element(o.horizons_s.begin(), o.horizons_s.end());
  std::vector<int> channels = o.channels;
  if (channels.empty())
    for (int i = 0; i < nq; ++i) channels.push_back(i);
  for (int c : channels)
    if (c < 0 || c >= nq) throw std::invalid_argument("FitDisturbance: channel out of range");
  ArmData data = model.MakeData();
  std::vector<Eigen::MatrixXd> pressures;
  pressures.reserve(logs.size());
  for (const auto& log : logs) {
    if (!log.has_q() || log.q.cols() != nq)
      throw std::invalid_argument(log.source + ": the disturbance fit needs q of the arm's size");
    pressures.push_back(ActualChamberPressures(log, model.params()));
  }
  // Windows and the real error curve.
  DisturbanceFit fit;
  fit.horizons_s = o.horizons_s;
  std::vector<Window> windows;
  Eigen::MatrixXd real_ss = Eigen::MatrixXd::Zero(nh, nq);
  for (size_t l = 0; l < logs.size(); ++l) {
    const TimeSeriesLog& log = logs[l];
    for (auto [b, e] : log.ContiguousPieces(o.max_gap_s)) {
      if (e - b < o.smoothing.degree + 2 || log.time[e - 1] - log.time[b] < h_max) continue;
      const SmoothedSignal s =
          SmoothDerivatives(log.time.segment(b, e - b), log.q.middleRows(b, e - b), o.smoothing);
      int k_from = b;  // windows start later and later: one pass over the piece for all
      for (double t0 = log.time[b]; t0 + h_max <= log.time[e - 1] + 1e-9; t0 += o.stride_s) {
        Window w;
        w.log = &log;
        w.pressures = &pressures[l];
        w.k0 = k_from;
        while (log.time[w.k0] < t0 - 1e-9) ++w.k0;
        k_from = w.k0;
        if (log.time[w.k0] + h_max > log.time[e - 1] + 1e-9) break;
        w.k1 = w.k0 + 1;
        while (w.k1 < e && log.time[w.k1] - log.time[w.k0] <= h_max + 0.5 * o.max_gap_s) ++w.k1;
        for (double h : o.horizons_s) {
          int best = w.k0 + 1;
          for (int k = w.k0 + 1; k < w.k1; ++k)
            if (std::abs(log.time[k] - log.time[w.k0] - h) <
                std::abs(log.time[best] - log.time[w.k0] - h))
              best = k;
          w.at.push_back(best - w.k0);
        }
        w.q0 = s.value.row(w.k0 - b).transpose();
        w.dq0 = s.d1.row(w.k0 - b).transpose();
        Eigen::MatrixXd q, dq;
        if (!SimulateArm(model, data, log.time, pressures[l], w.k0, w.k1, w.q0, w.dq0,
                         o.simulation, &q, &dq))
          continue;
        w.q_det.resize(nh, nq);
        for (int h = 0; h < nh; ++h) {
          w.q_det.row(h) = q.row(w.at[h]);
          real_ss.row(h) += (q.row(w.at[h]) - log.q.row(w.k0 + w.at[h])).array().square().matrix();
        }
        windows.push_back(std::move(w));
        t0 = log.time[windows.back().k0];
      }
    }
  }
  fit.windows = static_cast<int>(windows.size());
  if (windows.empty()) throw std::invalid_argument("FitDisturbance: no window fits in the logs");
  fit.real_rms_rad = (real_ss / windows.size()).cwiseSqrt();
  fit.target_rms_rad = fit.real_rms_rad;
  Eigen::MatrixXd log_target(nh, nq);
  for (int h = 0; h < nh; ++h)
    for (int i = 0; i < nq; ++i) {
      const double noise2 = q_noise_rad.size() == nq ? q_noise_rad[i] * q_noise_rad[i] : 0.0;
      const double v = fit.real_rms_rad(h, i) * fit.real_rms_rad(h, i) - noise2;
      fit.target_rms_rad(h, i) = v > 0 ? std::sqrt(v) : 0.0;
      // Scored: the fitted channels' own coordinates (a coordinate no fitted channel drives
      // would pull the others' σ up to explain it).
      const bool scored = std::find(channels.begin(), channels.end(), i) != channels.end();
      log_target(h, i) = v > 0 && scored ? std::log(std::sqrt(v))
                                         : std::numeric_limits<double>::quiet_NaN();
    }
  // Per-channel response tables: mean squared spread per unit variance, per τ of the grid.
  std::vector<std::vector<Eigen::MatrixXd>> g2(nq);
  std::vector<double> log_tau;
  for (double t : o.tau_grid_s) log_tau.push_back(std::log(t));
  for (int c : channels) {
    for (double tau : o.tau_grid_s) {
      if (o.progress)
        o.progress(fmt::format("disturbance: channel {}, correlation time {:g} s ({} windows)", c,
                               tau, windows.size()));
      Eigen::MatrixXd acc = Eigen::MatrixXd::Zero(nh, nq);
      int runs = 0;
      for (size_t wi = 0; wi < windows.size(); ++wi) {
        for (int s = 0; s < o.seeds; ++s) {
          ColouredNoiseOptions no;
          no.std = Eigen::VectorXd::Zero(nq);
          no.std[c] = o.unit_std_nm;
          no.correlation_time_s = Eigen::VectorXd::Constant(nq, tau);
          no.step_s = o.step_s;
          no.seed = SplitMixSeed(SplitMixSeed(o.seed, wi), s);
          ColouredNoise noise(no);
          Eigen::MatrixXd dev;
          if (!Deviation(model, data, windows[wi], o.simulation, &noise, &dev)) continue;
          acc += dev.array().square().matrix();
          ++runs;
        }
      }
      g2[c].push_back(acc / std::max(1, runs) / (o.unit_std_nm * o.unit_std_nm));
    }
  }
  // Fit (log σ, log τ) per channel; starts at each grid τ (all channels alike).
  VarianceModel vm{&g2, &log_tau, channels};
  const int ncf = static_cast<int>(channels.size());
  std::vector<double> best_x;
  double best_cost = std::numeric_limits<double>::infinity();
  for (double lt0 : log_tau) {
    std::vector<double> x(2 * ncf);
    for (int c = 0; c < ncf; ++c) {
      x[c] = std::log(o.unit_std_nm);
      x[ncf + c] = lt0;
    }
    ceres::Problem problem;
    auto* cost = new ceres::DynamicNumericDiffCostFunction<CurveResidual, ceres::CENTRAL>(
        new CurveResidual{&vm, &log_target});
    cost->AddParameterBlock(2 * ncf);
    cost->SetNumResiduals(nh * nq);
    problem.AddResidualBlock(cost, nullptr, x.data());
    for (int c = 0; c < ncf; ++c) {
      problem.SetParameterLowerBound(x.data(), ncf + c, log_tau.front());
      problem.SetParameterUpperBound(x.data(), ncf + c, log_tau.back());
      problem.SetParameterLowerBound(x.data(), c, std::log(1e-8));
      problem.SetParameterUpperBound(x.data(), c, std::log(10.0));
    }
    ceres::Solver::Options so;
    so.max_num_iterations = 200;
    so.linear_solver_type = ceres::DENSE_QR;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    if (summary.IsSolutionUsable() && summary.final_cost < best_cost)
      best_cost = summary.final_cost, best_x = x;
  }
  if (best_x.empty()) throw std::runtime_error("FitDisturbance: the curve fit failed");
  fit.std_nm = Eigen::VectorXd::Zero(nq);
  fit.correlation_time_s = Eigen::VectorXd::Constant(nq, 0.1);
  for (int c = 0; c < ncf; ++c) {
    fit.std_nm[channels[c]] = std::exp(best_x[c]);
    fit.correlation_time_s[channels[c]] = std::exp(best_x[ncf + c]);
  }
  // The fitted twin's curve: all channels at once, fresh seeds.
  Eigen::MatrixXd acc = Eigen::MatrixXd::Zero(nh, nq);
  int runs = 0;
  for (size_t wi = 0; wi < windows.size(); ++wi) {
    for (int s = 0; s < o.verify_seeds; ++s) {
      ColouredNoiseOptions no;
      no.std = fit.std_nm;
      no.correlation_time_s = fit.correlation_time_s;
      no.step_s = o.step_s;
      no.seed = SplitMixSeed(SplitMixSeed(o.seed + 1, wi), s);
      ColouredNoise noise(no);
      Eigen::MatrixXd dev;
      if (!Deviation(model, data, windows[wi], o.simulation, &noise, &dev)) continue;
      acc += dev.array().square().matrix();
      ++runs;
    }
  }
  fit.twin_rms_rad = (acc / std::max(1, runs)).cwiseSqrt();
  return fit;
}

std::string DisturbanceFit::Report() const {
  std::string s = fmt::format("{} windows; per coordinate: std_nm, correlation_time_s, then the "
                              "prediction error (rad) at each horizon: real (target without "
                              "measurement noise) / fitted twin\n",
                              windows);
  s += fmt::format("{:>5} {:>10} {:>8} |", "coord", "std_nm", "tau_s");
  for (double h : horizons_s) s += fmt::format(" {:>22}", fmt::format("h = {:g} s", h));
  s += "\n";
  for (int i = 0; i < std_nm.size(); ++i) {
    s += fmt::format("{:>5} {:>10.3g} {:>8.3g} |", i, std_nm[i], correlation_time_s[i]);
    for (size_t h = 0; h < horizons_s.size(); ++h)
      s += fmt::format(" {:>22}", fmt::format("{:.4f} ({:.4f}) / {:.4f}", real_rms_rad(h, i),
                                              target_rms_rad(h, i), twin_rms_rad(h, i)));
    s += "\n";
  }
  return s;
}

// ---------------------------------------------------------------------------------------------

namespace {

std::string List(const Eigen::VectorXd& v) {
  std::string s = "[";
  for (int i = 0; i < v.size(); ++i)
    s += v[i] == std::round(v[i]) && std::abs(v[i]) < 1e9
             ? fmt::format("{}{:.0f}", i ? ", " : "", v[i])
             : fmt::format("{}{:.4g}", i ? ", " : "", v[i]);
  return s + "]";
}

std::string List(const std::vector<ValveResponse>& valves, double ValveResponse::*field) {
  Eigen::VectorXd v(valves.size());
  for (size_t i = 0; i < valves.size(); ++i) v[i] = valves[i].*field;
  return List(v);
}

}  // namespace

std::string TwinYaml(const TwinParams& p, const std::string& provenance) {
  std::string s =
      "# TwinPlant: the twin of the real SoPrA (plants/twin_plant.h, docs/twin.md): the arm "
      "identified from the\n"
      "# lab's real logs (data/sopra), integrated as the cvode plant integrates it, with what the "
      "real arm\n"
      "# shows and the identified model leaves out, each part fitted from data/sopra and "
      "switchable\n"
      "# (enabled: false turns a part off; every part off is the cvode plant on the identified "
      "arm).\n"
      "# Regenerate the fitted numbers with `softmpc identify --fit twin` "
      "(identification/README.md).\n"
      "# SI units: m, rad, s, Pa, N m.\n";
  std::string prov = provenance;
  size_t pos = 0;
  while (pos < prov.size()) {
    const size_t nl = prov.find('\n', pos);
    s += "# " + prov.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos) + "\n";
    if (nl == std::string::npos) break;
    pos = nl + 1;
  }
  s += "rtol: 1.0e-6\natol: 1.0e-8\n";
  s += fmt::format(
      "mismatch: {{arm_file: {}}}   # the plant's arm (relative to this file)\n", p.arm_file);
  s += fmt::format(
      "damping:                      # the arm's bending damping times scale: fitted in closed loop "
      "on replays\n"
      "  enabled: {:<19}# of the fit logs (softmpc paper --only twin_damping, "
      "docs/twin.md) to the\n"
      "  scale: {:<21}# real error's 2 Hz swing, which the identified damping "
      "leaves out\n",
      p.damping_scale > 0 ? "true" : "false",
      fmt::format("{:.4g}", p.damping_scale > 0 ? p.damping_scale : 1.0));
  if (p.stiffness_log_std.size() > 0)
    s += fmt::format(
        "arm_variation:                # the arm from run to run: each segment's bending stiffness "
        "times\n"
        "  enabled: true               # e^(sigma z), z drawn once per plant from its seed; sigma "
        "from the spread\n"
        "  stiffness_log_std: {}   # of the fit logs' own stiffness fits (per segment)\n",
        List(p.stiffness_log_std));
  s += "disturbance:                  # the motion the identified model does not explain: a "
       "coloured\n";
  s += "  enabled: true               # generalised force per curvature coordinate "
       "(common/coloured_noise.h)\n";
  s += fmt::format("  std_nm: {}                 # stationary standard deviation (N m)\n",
                   List(p.disturbance_std_nm));
  s += fmt::format("  correlation_time_s: {}     # correlation time (s)\n",
                   List(p.disturbance_correlation_time_s));
  s += fmt::format("  step_s: {:g}                                 # grid it is held on (s)\n",
                   p.disturbance_step_s);
  if (!p.residual_file.empty())
    s += fmt::format(
        "residual:                     # the systematic part of it: the learned residual force "
        "r(q, dq, C p)\n"
        "  enabled: false              # of `softmpc identify --fit residual` (fitted on the same "
        "logs) at the\n"
        "  file: {}   # plant's state, held on the disturbance's grid; off:\n"
        "                              # it barely moves the replays (docs/twin.md) and costs 2-3x "
        "the run time\n",
        p.residual_file);
  s += "valve_response:               # the valves as the valve log shows them, per chamber (base "
       "first)\n";
  s += "  enabled: true\n";
  s += fmt::format("  tau_s: {}        # first-order lag (s)\n", List(p.valves, &ValveResponse::tau_s));
  s += fmt::format("  dead_time_s: {}  # dead time (s)\n",
                   List(p.valves, &ValveResponse::dead_time_s));
  s += fmt::format("  overshoot: {}          # lead k: a step's command is delivered as\n",
                   List(p.valves, &ValveResponse::overshoot));
  s += fmt::format("  overshoot_time_s: {}  # c (1 + k e^(-t/tau_o)) before the lag\n",
                   List(p.valves, &ValveResponse::overshoot_time_s));
  s += fmt::format("  gain: {}               # static gain\n", List(p.valves, &ValveResponse::gain));
  s += fmt::format("  saturation_pa: {}  # highest pressure delivered (Pa)\n",
                   List(p.valves, &ValveResponse::saturation_pa));
  s += "measurement:                  # curvature as the lab's motion capture gave it\n";
  s += "  enabled: true\n";
  s += fmt::format("  q_noise_rad: {}   # white noise on each measured curvature coordinate (rad)\n",
                   List(p.q_noise_rad));
  s += fmt::format("  latency_s: {:.4g}                      # age of a measurement when it is "
                   "delivered (s)\n",
                   p.latency_s);
  s += fmt::format("  dropout_rate_hz: {:.4g}                # dropouts start as a Poisson process "
                   "(1/s) ...\n",
                   p.dropout_rate_hz);
  s += fmt::format("  dropout_mean_s: {:.4g}                 # ... and last exponentially "
                   "distributed times (s): the last\n",
                   p.dropout_mean_s);
  s += "                                      # frame is held meanwhile\n";
  if (p.tip.coefficients.rows() == 3) {
    s += "  tip_offset:                       # the logged (motion-capture) tip minus the kinematics "
         "of the logged q:\n";
    s += "    enabled: false                  # g(q) on 1, q_i, q_i q_j (i <= j) of the measured "
         "q, plus coloured noise;\n"
         "                                    # off: it would add noise the q noise already puts "
         "on the tip (docs/twin.md)\n";
    const char* axes[] = {"x_m", "y_m", "z_m"};
    for (int a = 0; a < 3; ++a)
      s += fmt::format("    {}: {}\n", axes[a], List(p.tip.coefficients.row(a).transpose()));
    s += fmt::format("    std_m: {}   # the rest: std per axis (m)\n", List(p.tip.std_m));
    s += fmt::format("    correlation_time_s: {}   # and its correlation time (s)\n",
                     List(p.tip.correlation_time_s));
  }
  s += "  tip_connector: true                 # false: the tip frame leaves the last connector out, "
       "as the\n"
       "                                      # lab's kinematics of its logged tip (applies with "
       "enabled: false)\n"
       "  tip_from_markers: true             # the tip's position from the true q (motion "
       "capture's markers), not\n"
       "                                      # the noisy measured q (its rotation stays the "
       "measured q's)\n"
       "  velocity_interval_s: 0.01          # each measurement carries the motion-capture frame "
       "this long before\n"
       "                                      # (its own noise): the lab's curvature calculator "
       "differentiated its last\n"
       "                                      # two frames at 100 Hz (an estimator with velocity: "
       "frames does)\n";
  return s;
}

namespace {

// The rest of the tip offset split into the q noise seen through the tip Jacobian and a
// coloured part (TipOffsetFit's comment): lag-one and lag-two autocovariances per axis over
// the pieces, then the white part's variance regressed on J_ai².
void SplitQNoise(const Eigen::MatrixXd& r, const std::vector<std::pair<int, int>>& pieces,
                 const std::vector<Eigen::MatrixXd>& jacobians_sq, double dt,
                 const Eigen::VectorXd& q_noise_shape, TipOffsetFit* fit) {
  const int n = static_cast<int>(r.rows());
  const int nq = jacobians_sq.empty() ? 0 : static_cast<int>(jacobians_sq.front().cols());
  Eigen::Vector3d coloured_var = Eigen::Vector3d::Zero();
  for (int a = 0; a < 3; ++a) {
    constexpr int kLags = 5;
    Eigen::Matrix<double, kLags, 1> g = Eigen::Matrix<double, kLags, 1>::Zero();
    Eigen::Matrix<double, kLags, 1> count = Eigen::Matrix<double, kLags, 1>::Zero();
    for (const auto& [b, e] : pieces)
      for (int k = b; k < e; ++k)
        for (int l = 0; l < kLags && k + l < e; ++l) g[l] += r(k, a) * r(k + l, a), count[l] += 1;
    for (int l = 0; l < kLags; ++l) g[l] = count[l] > 0 ? g[l] / count[l] : 0.0;
    fit->rest_autocorrelation.row(a) = g[0] > 0 ? (g / g[0]).transpose().eval()
                                                : Eigen::Matrix<double, 1, kLags>::Zero().eval();
    // The coloured part as a second-order autoregression c_k = a1 c_k-1 + a2 c_k-2 + e_k (a
    // damped oscillation or, a2 = 0, a first-order decay): its Yule-Walker equations at lags 3
    // and 4 involve only lags 1-4, which the white part leaves alone; the equation at lag 1,
    // γ1 = a1 γc0 + a2 γ1, then gives the coloured variance γc0. No lag-one covariance: nothing
    // coloured to tell from white (all of it counts as white, an upper bound).
    double var = 0;
    if (g[1] > 0) {
      Eigen::Matrix2d A;
      A << g[2], g[1], g[3], g[2];
      const Eigen::Vector2d coef = A.fullPivLu().solve(Eigen::Vector2d(g[3], g[4]));
      const bool usable = coef.allFinite() && coef[0] > 1e-3 && std::abs(coef[1]) < 1;
      if (usable) var = g[1] * (1 - coef[1]) / coef[0];
      else if (g[2] > 0) var = g[1] * g[1] / g[2];   // the first-order decay's γ1² / γ2
    }
    coloured_var[a] = std::clamp(var, 0.0, g[0]);
    fit->coloured_std_m[a] = std::sqrt(coloured_var[a]);
    const double rho = coloured_var[a] > 0 ? std::clamp(g[1] / coloured_var[a], 1e-3, 0.999) : 0.0;
    fit->coloured_correlation_time_s[a] = rho > 0 && dt > 0 ? -dt / std::log(rho) : 0.0;
  }
  // The white part's variance against its model s² Σ_i shape_i² J_ai²: one scale s, whose
  // least-squares value (clamped at 0) is closed-form; the shape is not identifiable from the tip
  // alone (the segments' columns of J point nearly the same way).
  Eigen::VectorXd shape2 = Eigen::VectorXd::Ones(nq);
  if (q_noise_shape.size() == nq && q_noise_shape.squaredNorm() > 0)
    shape2 = q_noise_shape.cwiseAbs2() / q_noise_shape.cwiseAbs2().maxCoeff();
  double xy = 0, xx = 0;
  for (int k = 0; k < n; ++k)
    for (int a = 0; a < 3; ++a) {
      const double x = jacobians_sq[k].row(a).dot(shape2);
      xy += x * (r(k, a) * r(k, a) - coloured_var[a]);
      xx += x * x;
    }
  const double scale2 = xx > 0 ? std::max(0.0, xy / xx) : 0.0;
  const Eigen::VectorXd var = scale2 * shape2;
  fit->q_noise_rad = var.cwiseSqrt();
  Eigen::Vector3d white = Eigen::Vector3d::Zero();
  for (int k = 0; k < n; ++k) white += jacobians_sq[k] * var;
  fit->white_rms_m = n > 0 ? (white / n).cwiseSqrt().eval() : white;
}

}  // namespace

ArmVariationFit FitArmVariation(const ArmParams& arm, const std::vector<TimeSeriesLog>& logs,
                                ArmFitOptions options) {
  options.fit_stiffness = true;
  options.fit_damping = false;
  options.fit_actuation = false;
  options.fit_chamber_directions = false;
  const int ns = static_cast<int>(arm.segments.size());
  ArmVariationFit out;
  std::vector<Eigen::VectorXd> k, k_std;
  for (const TimeSeriesLog& log : logs) {
    ArmFitResult fit;
    try {
      fit = FitArmDynamics(arm, {log}, options);
    } catch (const std::invalid_argument& e) {
      out.skipped.push_back(log.source + ": " + e.what());
      continue;
    }
    if (!fit.usable || !fit.covariance_ok) {
      out.skipped.push_back(log.source + ": " +
                            (fit.usable ? std::string("no covariance") : fit.failure));
      continue;
    }
    Eigen::VectorXd v(ns), sd(ns);
    for (int s = 0; s < ns; ++s) v[s] = fit.segments[s].stiffness, sd[s] = fit.segments[s].stiffness_std;
    out.logs.push_back(log.source);
    k.push_back(v);
    k_std.push_back(sd);
  }
  const int n = static_cast<int>(k.size());
  if (n < 2)
    throw std::invalid_argument(fmt::format(
        "FitArmVariation: {} log(s) gave a usable stiffness fit; the spread between runs needs two",
        n));
  out.stiffness.resize(n, ns);
  out.stiffness_std.resize(n, ns);
  for (int l = 0; l < n; ++l) {
    out.stiffness.row(l) = k[l].transpose();
    out.stiffness_std.row(l) = k_std[l].transpose();
  }
  out.between_log_std.resize(ns);
  out.within_log_std.resize(ns);
  out.log_std.resize(ns);
  for (int s = 0; s < ns; ++s) {
    const Eigen::ArrayXd lk = out.stiffness.col(s).array().log();
    const double between = (lk - lk.mean()).square().sum() / (n - 1);
    const double within =
        (out.stiffness_std.col(s).array() / out.stiffness.col(s).array()).square().mean();
    out.between_log_std[s] = std::sqrt(between);
    out.within_log_std[s] = std::sqrt(within);
    out.log_std[s] = std::sqrt(std::max(0.0, between - within));
  }
  return out;
}

std::string ArmVariationFit::Report() const {
  std::string s = "arm_variation: each log's own bending stiffness (only the stiffness free):\n";
  for (size_t l = 0; l < logs.size(); ++l) {
    s += fmt::format("  {}:", logs[l]);
    for (Eigen::Index j = 0; j < stiffness.cols(); ++j)
      s += fmt::format("  segment {} {:.5g} (std {:.2g})", j, stiffness(l, j), stiffness_std(l, j));
    s += "\n";
  }
  for (const std::string& why : skipped) s += "  left out: " + why + "\n";
  s += fmt::format(
      "  ln k between the logs: std {}; the estimates' own: {}; written sigma (between less "
      "within, in variance): {}\n",
      fmt::format("{:.4f}", fmt::join(between_log_std, ", ")),
      fmt::format("{:.4f}", fmt::join(within_log_std, ", ")),
      fmt::format("{:.4f}", fmt::join(log_std, ", ")));
  return s;
}

TipOffsetFit FitTipOffset(const ArmModel& frames_model, const std::vector<TimeSeriesLog>& logs,
                          double max_gap_s, const Eigen::VectorXd& q_noise_shape) {
  ArmData data = frames_model.MakeData();
  const int nq = frames_model.nq();
  const int nf = (nq + 1) * (nq + 2) / 2;
  std::vector<Eigen::VectorXd> features;
  std::vector<Eigen::Vector3d> offsets;
  std::vector<Eigen::MatrixXd> jacobians_sq;  // J_ai² at each sample (3 × nq)
  std::vector<std::pair<int, int>> pieces;  // [begin, end) into the samples
  std::vector<double> intervals;
  for (const TimeSeriesLog& log : logs) {
    if (!log.has_tip() || !log.has_q() || log.q.cols() != nq) continue;
    for (const auto& [b, e] : log.ContiguousPieces(max_gap_s)) {
      const int first = static_cast<int>(features.size());
      for (int k = b; k < e; ++k) {
        const Eigen::VectorXd q = log.q.row(k).transpose();
        Kinematics(frames_model, data, q);
        features.push_back(QuadraticFeatures(q));
        offsets.push_back(log.tip.row(k).transpose() - data.tip);
        jacobians_sq.push_back(data.tip_jacobian.cwiseAbs2());
        if (k > b) intervals.push_back(log.time[k] - log.time[k - 1]);
      }
      pieces.emplace_back(first, static_cast<int>(features.size()));
    }
  }
  const int n = static_cast<int>(features.size());
  if (n < 2 * nf)
    throw std::invalid_argument(fmt::format(
        "FitTipOffset: {} samples with a logged tip and q; the {} features need at least {}", n,
        nf, 2 * nf));
  Eigen::MatrixXd phi(n, nf), d(n, 3);
  for (int k = 0; k < n; ++k) {
    phi.row(k) = features[k].transpose();
    d.row(k) = offsets[k].transpose();
  }
  TipOffsetFit fit;
  fit.samples = n;
  fit.coefficients = phi.colPivHouseholderQr().solve(d).transpose();
  const Eigen::MatrixXd r = d - phi * fit.coefficients.transpose();
  fit.mean_m = d.colwise().mean().transpose();
  fit.raw_rms_m = (d.colwise().squaredNorm() / n).cwiseSqrt().transpose();
  fit.std_m = (r.colwise().squaredNorm() / n).cwiseSqrt().transpose();
  std::nth_element(intervals.begin(), intervals.begin() + intervals.size() / 2, intervals.end());
  const double dt = intervals.empty() ? 0.0 : intervals[intervals.size() / 2];
  for (int a = 0; a < 3; ++a) {
    double lag = 0, zero = 0;
    for (const auto& [b, e] : pieces)
      for (int k = b; k < e; ++k) {
        zero += r(k, a) * r(k, a);
        if (k + 1 < e) lag += r(k, a) * r(k + 1, a);
      }
    const double rho = std::clamp(zero > 0 ? lag / zero : 0.0, 1e-3, 0.999);
    fit.correlation_time_s[a] = dt > 0 ? -dt / std::log(rho) : 1e-3;
  }
  SplitQNoise(r, pieces, jacobians_sq, dt, q_noise_shape, &fit);
  return fit;
}

std::string TipOffsetFit::Report() const {
  const Eigen::Vector3d mean_mm = 1e3 * mean_m, rms_mm = 1e3 * raw_rms_m, std_mm = 1e3 * std_m;
  return fmt::format(
      "  tip offset (logged tip minus the kinematics of the logged q, {} samples): mean {} mm, "
      "RMS {} mm; after the quadratic in q: std {} mm, correlation time {} s\n",
      samples, fmt::format("{:.1f}", fmt::join(mean_mm, ", ")),
      fmt::format("{:.1f}", fmt::join(rms_mm, ", ")),
      fmt::format("{:.1f}", fmt::join(std_mm, ", ")),
      fmt::format("{:.3f}", fmt::join(correlation_time_s, ", "))) +
         fmt::format(
             "  that rest's autocorrelation at lags 0-4 (x; y; z): {}\n"
             "  split into white q noise and a second-order autoregressive coloured part (Yule-Walker "
             "at lags 1-4, the white part against the tip Jacobian, one scale on the given shape): q "
             "noise {} rad (its part of the rest {} mm RMS), a coloured part of std {} mm, lag-one "
             "correlation time {} s\n",
             fmt::format("{:.2f}; {:.2f}; {:.2f}", fmt::join(rest_autocorrelation.row(0), " "),
                         fmt::join(rest_autocorrelation.row(1), " "),
                         fmt::join(rest_autocorrelation.row(2), " ")),
             fmt::format("{:.5f}", fmt::join(q_noise_rad, ", ")),
             fmt::format("{:.1f}", fmt::join(1e3 * white_rms_m, ", ")),
             fmt::format("{:.1f}", fmt::join(1e3 * coloured_std_m, ", ")),
             fmt::format("{:.3f}", fmt::join(coloured_correlation_time_s, ", ")));
}

}  // namespace softmpc
