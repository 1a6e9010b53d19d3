#include "identification/pressure_fit.h"

#include "identification/internal/solver_log.h"
#include "identification/residual_correlation.h"

#include <ceres/ceres.h>
#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

namespace softmpc {

bool PressureFitOptions::IsValid(std::string* why) const {
  if (!(initial_tau_s > 0)) return *why = "initial_tau_s must be > 0", false;
  if (!(max_dead_time_s >= 0) || !std::isfinite(max_dead_time_s))
    return *why = "max_dead_time_s must be finite and >= 0", false;
  if (!(scan_dead_time_step_s > 0)) return *why = "scan_dead_time_step_s must be > 0", false;
  for (double t : scan_tau_s)
    if (!(t > 0)) return *why = "scan_tau_s entries must be > 0", false;
  if (!(huber_delta_pa > 0)) return *why = "huber_delta_pa must be > 0", false;
  if (!(min_excitation_pa >= 0)) return *why = "min_excitation_pa must be >= 0", false;
  if (max_iterations < 1) return *why = "max_iterations must be >= 1", false;
  if (!(correlation_lag_s >= 0)) return *why = "correlation_lag_s must be >= 0", false;
  if (!(creep_initial_tau_s > 0)) return *why = "creep_initial_tau_s must be > 0", false;
  if (!(creep_max_fraction > 0 && creep_max_fraction < 1))
    return *why = "creep_max_fraction must be in (0, 1)", false;
  if (!(creep_initial_fraction >= 0 && creep_initial_fraction <= creep_max_fraction))
    return *why = "creep_initial_fraction must be in [0, creep_max_fraction]", false;
  return true;
}

namespace {

// One contiguous piece of one chamber.
struct ValvePiece {
  Eigen::VectorXd t, u, y;
};

// y(t_k) = x(t_k − T_d) of the lag τ ẋ = g u − x under zero-order hold, x(t₀) = y0.
template <typename T, typename Out>
void ValveOutput(const ValvePiece& p, const T& tau, const T& dead, const T& gain, const T& y0,
                 Out&& out) {
  using std::exp;
  const int n = static_cast<int>(p.t.size());
  // State at the sample instants, advanced lazily as the delayed time moves forward.
  T x = y0;            // x(t_j)
  int j = 0;           // t_j ≤ delayed time < t_{j+1}
  for (int k = 0; k < n; ++k) {
    T s = T(p.t[k]) - dead;  // delayed time
    if (s <= T(p.t[0])) {
      out(k, y0);
      continue;
    }
    while (j + 1 < n && T(p.t[j + 1]) <= s) {
      T target = gain * p.u[j];
      x = target + (x - target) * exp(-(p.t[j + 1] - p.t[j]) / tau);
      ++j;
    }
    T target = gain * p.u[j];
    out(k, target + (x - target) * exp(-(s - p.t[j]) / tau));
  }
}

// The same with a slow creep in parallel: a fraction β of the (delayed) command goes through a
// second lag τ_s: x = x_f + x_s, τ ẋ_f = g(1 − β)u − x_f, τ_s ẋ_s = gβu − x_s, x_f(t₀) + x_s(t₀) =
// y0 split in the same proportion.
template <typename T, typename Out>
void CreepOutput(const ValvePiece& p, const T& tau, const T& tau_slow, const T& beta,
                 const T& dead, const T& gain, const T& y0, Out&& out) {
  using std::exp;
  const int n = static_cast<int>(p.t.size());
  T xf = (1.0 - beta) * y0, xs = beta * y0;
  int j = 0;
  for (int k = 0; k < n; ++k) {
    T s = T(p.t[k]) - dead;
    if (s <= T(p.t[0])) {
      out(k, y0);
      continue;
    }
    while (j + 1 < n && T(p.t[j + 1]) <= s) {
      const double h = p.t[j + 1] - p.t[j];
      T tf = gain * (1.0 - beta) * p.u[j], ts = gain * beta * p.u[j];
      xf = tf + (xf - tf) * exp(-h / tau);
      xs = ts + (xs - ts) * exp(-h / tau_slow);
      ++j;
    }
    T tf = gain * (1.0 - beta) * p.u[j], ts = gain * beta * p.u[j];
    out(k, tf + (xf - tf) * exp(-(s - p.t[j]) / tau) + ts + (xs - ts) * exp(-(s - p.t[j]) / tau_slow));
  }
}


struct ValveResidual {
  ValveResidual(const ValvePiece* piece, double delta) : piece(piece), delta(delta) {}
  template <typename T>
  bool operator()(const T* log_tau, const T* dead, const T* gain, T* residuals) const {
    using std::exp;
    T tau = exp(log_tau[0]);
    ValveOutput(*piece, tau, dead[0], gain[0], T(piece->y[0]), [&](int k, const T& y) {
      residuals[k] = HuberResidual(y - piece->y[k], delta);
    });
    return true;
  }
  const ValvePiece* piece;
  double delta;
};

struct CreepResidual {
  CreepResidual(const ValvePiece* piece, double delta) : piece(piece), delta(delta) {}
  template <typename T>
  bool operator()(const T* log_tau, const T* dead, const T* gain, const T* log_tau_slow,
                  const T* beta, T* residuals) const {
    using std::exp;
    CreepOutput(*piece, exp(log_tau[0]), exp(log_tau_slow[0]), beta[0], dead[0], gain[0],
                T(piece->y[0]), [&](int k, const T& y) {
                  residuals[k] = HuberResidual(y - piece->y[k], delta);
                });
    return true;
  }
  const ValvePiece* piece;
  double delta;
};

double Rmse(const std::vector<ValvePiece>& pieces, double tau, double dead, double gain) {
  double ss = 0;
  int n = 0;
  for (const auto& p : pieces) {
    ValveOutput(p, tau, dead, gain, p.y[0], [&](int k, double y) {
      ss += (y - p.y[k]) * (y - p.y[k]);
      ++n;
    });
  }
  return n ? std::sqrt(ss / n) : 0.0;
}

double HuberCost(const std::vector<ValvePiece>& pieces, double tau, double dead, double gain,
                 double delta) {
  double c = 0;
  for (const auto& p : pieces)
    ValveOutput(p, tau, dead, gain, p.y[0], [&](int k, double y) {
      double r = HuberResidual(y - p.y[k], delta);
      c += r * r;
    });
  return c;
}

struct FitOutcome {
  double tau = 0, dead = 0, gain = 1;
  double tau_std = 0, dead_std = 0, gain_std = 0;
  double inflation = 1;
  bool converged = false;
  std::string message;
};

// Ceres' options of the valve fits: dense QR (a handful of parameters) and the fit's tolerances.
ceres::Solver::Options SolverOptions(const PressureFitOptions& options) {
  ceres::Solver::Options so;
  so.max_num_iterations = options.max_iterations;
  so.linear_solver_type = ceres::DENSE_QR;
  so.function_tolerance = options.function_tolerance;
  so.parameter_tolerance = options.parameter_tolerance;
  so.gradient_tolerance = options.gradient_tolerance;
  return so;
}

// The samples the coarse scan evaluates: every piece when they hold at most kScanSamples, else
// every k-th block of kScanBlock contiguous samples (each block simulated from its own first
// measured value, as a piece), so the scan costs O(kScanSamples) per grid point at any log length
// and still sees the whole log's steps. The continuous fit always uses every sample.
constexpr long kScanSamples = 100000;
constexpr int kScanBlock = 2000;
std::vector<ValvePiece> ScanSubset(const std::vector<ValvePiece>& pieces) {
  long total = 0;
  for (const auto& p : pieces) total += p.t.size();
  if (total <= kScanSamples) return pieces;
  const long stride = (total + kScanSamples - 1) / kScanSamples;  // take 1 block in `stride`
  std::vector<ValvePiece> blocks;
  long index = 0;
  for (const auto& p : pieces) {
    const int n = static_cast<int>(p.t.size());
    for (int b = 0; b < n; b += kScanBlock, ++index) {
      if (index % stride != 0) continue;
      const int len = std::min(kScanBlock, n - b);
      if (len < 3) continue;
      blocks.push_back({p.t.segment(b, len), p.u.segment(b, len), p.y.segment(b, len)});
    }
  }
  return blocks.empty() ? pieces : blocks;
}

// (JᵀJ)⁻¹ of the free parameters among (log τ, T_d, g) at the solution, as ceres::Covariance's
// DENSE_SVD with null_space_rank −1 gives it (singular values below √1e-14 of the largest
// dropped: a pseudo-inverse), from R of a QR of J folded in 4096 rows at a time: memory of one
// block instead of J, its sparse copy and an SVD's workspace (those were half the valve fit's
// peak on a long log).
bool ValveCovariance(const std::vector<ValvePiece>& pieces, double log_tau, double dead,
                     double gain, bool fit_dead, bool fit_gain, double delta,
                     Eigen::Matrix3d* covariance) {
  using J = ceres::Jet<double, 3>;
  std::vector<int> free = {0};
  if (fit_dead) free.push_back(1);
  if (fit_gain) free.push_back(2);
  const int k = static_cast<int>(free.size());
  constexpr int kBlock = 4096;
  Eigen::MatrixXd stack(k + kBlock, k);
  stack.setZero();
  int rows = k;  // the first k rows hold R (zero at the start)
  bool finite = true;
  auto fold = [&]() {
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(stack.topRows(rows));
    const Eigen::MatrixXd r = qr.matrixQR().topRows(k).triangularView<Eigen::Upper>();
    stack.topRows(k) = r;
    rows = k;
  };
  const J lt(log_tau, 0), d(dead, 1), g(gain, 2);
  for (const auto& p : pieces) {
    ValveOutput(p, exp(lt), d, g, J(p.y[0]), [&](int i, const J& y) {
      const J r = HuberResidual(y - p.y[i], delta);
      for (int c = 0; c < k; ++c) stack(rows, c) = r.v[free[c]];
      finite = finite && std::isfinite(r.a) && r.v.allFinite();
      if (++rows == k + kBlock) fold();
    });
  }
  fold();
  if (!finite) return false;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(stack.topRows(k), Eigen::ComputeFullV);
  const Eigen::VectorXd& sv = svd.singularValues();
  if (!(sv[0] > 0)) return false;
  Eigen::VectorXd inv2 = Eigen::VectorXd::Zero(k);
  for (int i = 0; i < k && sv[i] / sv[0] >= std::sqrt(1e-14); ++i) inv2[i] = 1.0 / (sv[i] * sv[i]);
  const Eigen::MatrixXd cov = svd.matrixV() * inv2.asDiagonal() * svd.matrixV().transpose();
  covariance->setZero();
  for (int a = 0; a < k; ++a)
    for (int b = 0; b < k; ++b) (*covariance)(free[a], free[b]) = cov(a, b);
  return true;
}

FitOutcome FitPieces(const std::vector<ValvePiece>& pieces, const PressureFitOptions& options,
                     bool fit_dead) {
  // Coarse scan for a starting point; the continuous fit then moves freely between grid values.
  double best = std::numeric_limits<double>::infinity();
  FitOutcome start;
  start.tau = options.initial_tau_s;
  // A dead time beyond the longest piece cannot show in any residual: the bound (and so the
  // scan's length) is at most that piece's span, whatever max_dead_time_s asks.
  double longest = 0;
  for (const auto& p : pieces)
    if (p.t.size() > 1) longest = std::max(longest, p.t[p.t.size() - 1] - p.t[0]);
  const double max_dead = fit_dead ? std::min(options.max_dead_time_s, longest) : 0.0;
  std::vector<double> taus = options.scan_tau_s;
  taus.push_back(options.initial_tau_s);
  // At most 2000 scan points over the bound, each on at most kScanSamples samples: the scan
  // costs O(2000 · kScanSamples) at any bound and log length.
  const double step = std::max(options.scan_dead_time_step_s, max_dead / 2000);
  const std::vector<ValvePiece> scan = ScanSubset(pieces);
  for (double d = 0; d <= max_dead + 1e-12; d += step) {
    for (double tau : taus) {
      double c = HuberCost(scan, tau, d, 1.0, options.huber_delta_pa);
      if (c < best) best = c, start.tau = tau, start.dead = d;
    }
  }
  double log_tau = std::log(start.tau), dead = start.dead, gain = 1.0;
  ceres::Problem problem;
  int total = 0;
  for (const auto& p : pieces) {
    auto* cost = new ceres::AutoDiffCostFunction<ValveResidual, ceres::DYNAMIC, 1, 1, 1>(
        new ValveResidual(&p, options.huber_delta_pa), static_cast<int>(p.t.size()));
    problem.AddResidualBlock(cost, nullptr, &log_tau, &dead, &gain);
    total += static_cast<int>(p.t.size());
  }
  if (fit_dead && max_dead > 0) {
    problem.SetParameterLowerBound(&dead, 0, 0.0);
    problem.SetParameterUpperBound(&dead, 0, max_dead);
  } else {
    dead = 0;
    problem.SetParameterBlockConstant(&dead);
  }
  if (!options.fit_gain) problem.SetParameterBlockConstant(&gain);
  const ceres::Solver::Options so = SolverOptions(options);
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  FitOutcome out;
  out.tau = std::exp(log_tau);
  out.dead = dead;
  out.gain = gain;
  out.converged = summary.IsSolutionUsable() && summary.termination_type != ceres::NO_CONVERGENCE;
  out.message = DescribeSolve(summary);

  const bool dead_free = fit_dead && max_dead > 0;
  const int dof = std::max(1, total - 1 - dead_free - options.fit_gain);
  // Residual correlation (valve ringing, unmodelled creep) inflates the variance.
  std::vector<Eigen::VectorXd> series;
  double dt_sum = 0;
  long dt_n = 0;
  for (const auto& p : pieces) {
    Eigen::VectorXd r(p.t.size());
    ValveOutput(p, out.tau, out.dead, out.gain, p.y[0], [&](int k, double y) {
      r[k] = HuberResidual(y - p.y[k], options.huber_delta_pa);
    });
    series.push_back(std::move(r));
    dt_sum += p.t[p.t.size() - 1] - p.t[0];
    dt_n += p.t.size() - 1;
  }
  const int lags = options.correlation_lag_s > 0 && dt_n > 0
                       ? static_cast<int>(std::lround(options.correlation_lag_s / (dt_sum / dt_n)))
                       : 0;
  out.inflation = CorrelationInflation(series, lags);
  const double sigma2 = 2.0 * summary.final_cost / dof * out.inflation;
  Eigen::Matrix3d cov;
  if (summary.IsSolutionUsable() &&
      ValveCovariance(pieces, log_tau, dead, gain, dead_free, options.fit_gain,
                      options.huber_delta_pa, &cov)) {
    out.tau_std = out.tau * std::sqrt(std::max(0.0, cov(0, 0) * sigma2));
    if (dead_free) out.dead_std = std::sqrt(std::max(0.0, cov(1, 1) * sigma2));
    if (options.fit_gain) out.gain_std = std::sqrt(std::max(0.0, cov(2, 2) * sigma2));
  } else {
    out.message += "; covariance rank deficient";
  }
  return out;
}

// Lag + creep, started from the first-order fit; returns the robust RMS and fills `fit`.
void FitCreep(const std::vector<ValvePiece>& pieces, const PressureFitOptions& options,
              const FitOutcome& start, ChamberPressureFit* fit) {
  double log_tau = std::log(start.tau), dead = start.dead, gain = start.gain;
  double log_tau_slow = std::log(options.creep_initial_tau_s), beta = options.creep_initial_fraction;
  ceres::Problem problem;
  int total = 0;
  for (const auto& p : pieces) {
    auto* cost = new ceres::AutoDiffCostFunction<CreepResidual, ceres::DYNAMIC, 1, 1, 1, 1, 1>(
        new CreepResidual(&p, options.huber_delta_pa), static_cast<int>(p.t.size()));
    problem.AddResidualBlock(cost, nullptr, &log_tau, &dead, &gain, &log_tau_slow, &beta);
    total += static_cast<int>(p.t.size());
  }
  problem.SetParameterLowerBound(&dead, 0, 0.0);
  problem.SetParameterUpperBound(&dead, 0, std::max(options.max_dead_time_s, 1e-9));
  problem.SetParameterLowerBound(&beta, 0, 0.0);
  problem.SetParameterUpperBound(&beta, 0, options.creep_max_fraction);
  const ceres::Solver::Options so = SolverOptions(options);
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  fit->creep_fitted = summary.IsSolutionUsable();
  fit->creep_tau_s = std::exp(log_tau);
  fit->creep_dead_time_s = dead;
  fit->creep_tau_slow_s = std::exp(log_tau_slow);
  fit->creep_fraction = beta;
  fit->creep_gain = gain;
  fit->creep_robust_rms_pa = std::sqrt(2.0 * summary.final_cost / std::max(1, total));
}

}  // namespace

Eigen::VectorXd SimulateValve(const Eigen::Ref<const Eigen::VectorXd>& time,
                              const Eigen::Ref<const Eigen::VectorXd>& command, double y0,
                              double tau_s, double dead_time_s, double gain) {
  ValvePiece p{time, command, Eigen::VectorXd::Constant(time.size(), y0)};
  Eigen::VectorXd y(time.size());
  ValveOutput(p, tau_s, dead_time_s, gain, y0, [&](int k, double v) { y[k] = v; });
  return y;
}

ChamberSamples ChamberSamples::All(const std::vector<TimeSeriesLog>& logs, int nc) {
  ChamberSamples all;
  all.ranges.assign(nc, {});
  for (auto& per_log : all.ranges)
    for (const auto& log : logs) per_log.push_back({0, log.size()});
  return all;
}

ValveHoldout HoldOutLastStep(const std::vector<TimeSeriesLog>& logs, double min_step_pa) {
  if (logs.empty()) throw std::invalid_argument("HoldOutLastStep: no logs");
  const int nc = logs.front().num_chambers();
  ValveHoldout h;
  h.train.ranges.assign(nc, {});
  h.validate.ranges.assign(nc, {});
  h.steps.assign(nc, {});
  h.split_time_s.assign(nc, {});
  for (const auto& log : logs) {
    if (!log.has_p_cmd())
      throw std::invalid_argument(log.source + ": holding out a step needs commanded pressures");
    if (log.num_chambers() != nc)
      throw std::invalid_argument(fmt::format("{}: {} chambers, expected {} as in {}", log.source,
                                              log.num_chambers(), nc, logs.front().source));
    const int n = log.size();
    for (int c = 0; c < nc; ++c) {
      std::vector<int> steps;
      for (int k = 1; k < n; ++k)
        if (std::abs(log.p_cmd(k, c) - log.p_cmd(k - 1, c)) > min_step_pa) steps.push_back(k);
      h.steps[c].push_back(static_cast<int>(steps.size()));
      if (steps.size() < 2) {
        h.train.ranges[c].push_back({0, n});
        h.validate.ranges[c].push_back({n, n});
        h.split_time_s[c].push_back(std::numeric_limits<double>::quiet_NaN());
        continue;
      }
      const int a = steps[steps.size() - 2], b = steps.back();
      const double t_split = 0.5 * (log.time[a] + log.time[b]);
      int m = a + 1;
      while (m < b && log.time[m] < t_split) ++m;
      h.train.ranges[c].push_back({0, m});
      h.validate.ranges[c].push_back({m, n});
      h.split_time_s[c].push_back(log.time[m]);
    }
  }
  return h;
}

std::string ValveHoldout::Describe(const std::vector<TimeSeriesLog>& logs) const {
  std::string s;
  auto span = [&](const TimeSeriesLog& log, SampleRange r) {
    if (r.size() == 0) return std::string("none");
    return fmt::format("samples [{}, {}) t {:.3f}-{:.3f} s", r.begin, r.end, log.time[r.begin],
                       log.time[r.end - 1]);
  };
  for (size_t c = 0; c < train.ranges.size(); ++c) {
    for (size_t l = 0; l < logs.size(); ++l) {
      s += fmt::format("chamber {} {}: {} command steps; fit on {}; held out {}\n", c,
                       logs[l].source, steps[c][l], span(logs[l], train.ranges[c][l]),
                       span(logs[l], validate.ranges[c][l]));
    }
  }
  return s;
}

namespace {

void CheckSamples(const std::vector<TimeSeriesLog>& logs, int nc, const ChamberSamples& use) {
  if (static_cast<int>(use.ranges.size()) != nc)
    throw std::invalid_argument(
        fmt::format("sample ranges for {} chambers, the logs have {}", use.ranges.size(), nc));
  for (const auto& per_log : use.ranges) {
    if (per_log.size() != logs.size())
      throw std::invalid_argument(fmt::format("sample ranges for {} logs, expected {}",
                                              per_log.size(), logs.size()));
    for (size_t l = 0; l < logs.size(); ++l)
      if (per_log[l].begin < 0 || per_log[l].end > logs[l].size())
        throw std::invalid_argument(fmt::format("{}: sample range [{}, {}) outside its {} samples",
                                                logs[l].source, per_log[l].begin, per_log[l].end,
                                                logs[l].size()));
  }
}

// The contiguous pieces of log l for chamber c, cut to the used range, at least min_size long.
std::vector<ValvePiece> Pieces(const std::vector<TimeSeriesLog>& logs, int c,
                               const ChamberSamples& use, int min_size) {
  std::vector<ValvePiece> pieces;
  for (size_t l = 0; l < logs.size(); ++l) {
    const TimeSeriesLog& log = logs[l];
    const SampleRange r = use.ranges[c][l];
    for (auto [pb, pe] : log.ContiguousPieces()) {
      const int b = std::max(pb, r.begin), e = std::min(pe, r.end);
      if (e - b < min_size) continue;
      pieces.push_back({log.time.segment(b, e - b), log.p_cmd.col(c).segment(b, e - b),
                        log.p_meas.col(c).segment(b, e - b)});
    }
  }
  return pieces;
}

void CheckPressureLogs(const std::vector<TimeSeriesLog>& logs, const char* what) {
  if (logs.empty()) throw std::invalid_argument(std::string(what) + ": no logs");
  const int nc = logs.front().num_chambers();
  for (const auto& log : logs) {
    if (!log.has_p_cmd() || !log.has_p_meas())
      throw std::invalid_argument(log.source + ": " + what +
                                  " needs commanded and measured pressures");
    if (log.num_chambers() != nc)
      throw std::invalid_argument(fmt::format("{}: {} chambers, expected {} as in {}", log.source,
                                              log.num_chambers(), nc, logs.front().source));
  }
}

}  // namespace

PressureFitResult FitPressureDynamics(const std::vector<TimeSeriesLog>& logs,
                                      const PressureFitOptions& options) {
  if (logs.empty()) throw std::invalid_argument("FitPressureDynamics: no logs");
  return FitPressureDynamics(logs, options,
                             ChamberSamples::All(logs, logs.front().num_chambers()));
}

PressureFitResult FitPressureDynamics(const std::vector<TimeSeriesLog>& logs,
                                      const PressureFitOptions& options,
                                      const ChamberSamples& use) {
  SilenceSolverLogging();
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("PressureFitOptions: " + why);
  CheckPressureLogs(logs, "pressure fit");
  const int nc = logs.front().num_chambers();
  CheckSamples(logs, nc, use);
  PressureFitResult result;
  for (int c = 0; c < nc; ++c) {
    ChamberPressureFit fit;
    fit.chamber = c;
    std::vector<ValvePiece> pieces = Pieces(logs, c, use, 3);
    double range = 0;
    for (const auto& p : pieces) {
      range = std::max(range, p.u.maxCoeff() - p.u.minCoeff());
      fit.samples += static_cast<int>(p.t.size());
    }
    fit.excited = range > options.min_excitation_pa;
    if (!fit.excited) {
      fit.message = fmt::format("command range {:.0f} Pa below {:.0f} Pa: not fitted", range,
                                options.min_excitation_pa);
      result.chambers.push_back(fit);
      continue;
    }
    if (options.progress)
      options.progress(fmt::format("chamber {} of {}: {} samples", c, nc, fit.samples));
    FitOutcome full = FitPieces(pieces, options, options.fit_dead_time);
    FitOutcome lag = FitPieces(pieces, options, false);
    fit.converged = full.converged;
    fit.tau_s = full.tau;
    fit.dead_time_s = full.dead;
    fit.gain = full.gain;
    fit.tau_std_s = full.tau_std;
    fit.dead_time_std_s = full.dead_std;
    fit.gain_std = full.gain_std;
    fit.std_inflation = full.inflation;
    fit.rmse_pa = Rmse(pieces, full.tau, full.dead, full.gain);
    fit.pure_lag_tau_s = lag.tau;
    fit.pure_lag_rmse_pa = Rmse(pieces, lag.tau, 0.0, lag.gain);
    fit.robust_rms_pa = std::sqrt(
        HuberCost(pieces, full.tau, full.dead, full.gain, options.huber_delta_pa) / fit.samples);
    fit.pure_lag_robust_rms_pa = std::sqrt(
        HuberCost(pieces, lag.tau, 0.0, lag.gain, options.huber_delta_pa) / fit.samples);
    fit.message = full.message;
    if (options.fit_creep && options.fit_dead_time) FitCreep(pieces, options, full, &fit);
    result.chambers.push_back(fit);
  }
  return result;
}

ValveValidation ValidateValves(const std::vector<TimeSeriesLog>& logs,
                               const std::vector<ValveParams>& valves, double huber_delta_pa) {
  if (logs.empty()) throw std::invalid_argument("ValidateValves: no logs");
  return ValidateValves(logs, valves, huber_delta_pa,
                        ChamberSamples::All(logs, logs.front().num_chambers()));
}

ValveValidation ValidateValves(const std::vector<TimeSeriesLog>& logs,
                               const std::vector<ValveParams>& valves, double huber_delta_pa,
                               const ChamberSamples& use) {
  CheckPressureLogs(logs, "pressure validation");
  const int nc = logs.front().num_chambers();
  if (static_cast<int>(valves.size()) != nc)
    throw std::invalid_argument(
        fmt::format("{}: {} chambers, the arm has {}", logs.front().source, nc, valves.size()));
  CheckSamples(logs, nc, use);
  ValveValidation v;
  v.chambers.resize(nc);
  double ss_all = 0, sr_all = 0;
  for (int c = 0; c < nc; ++c) {
    double ss = 0, sr = 0;
    long n = 0;
    for (const auto& p : Pieces(logs, c, use, 1)) {
      ValveOutput(p, valves[c].tau_s, valves[c].dead_time_s, 1.0, p.y[0], [&](int k, double y) {
        const double r = y - p.y[k], h = HuberResidual(r, huber_delta_pa);
        ss += r * r;
        sr += h * h;
      });
      n += p.t.size();
    }
    v.chambers[c] = {n, n ? std::sqrt(ss / n) : 0.0, n ? std::sqrt(sr / n) : 0.0};
    ss_all += ss;
    sr_all += sr;
    v.samples += n;
  }
  if (v.samples) {
    v.rmse_pa = std::sqrt(ss_all / v.samples);
    v.robust_rms_pa = std::sqrt(sr_all / v.samples);
  }
  return v;
}

std::string PressureFitResult::Report() const {
  std::string s = fmt::format("{:>7} {:>16} {:>18} {:>14} {:>9} {:>11} {:>6} | pure lag: {:>7} {:>9} {:>11}\n",
                              "chamber", "tau_s (std)", "dead_time_s (std)", "gain (std)",
                              "rmse_Pa", "robust_Pa", "infl", "tau_s", "rmse_Pa", "robust_Pa");
  for (const auto& c : chambers) {
    if (!c.excited) {
      s += fmt::format("{:>7} {}\n", c.chamber, c.message);
      continue;
    }
    s += fmt::format(
        "{:>7} {:>7.4f} ({:.4f}) {:>8.4f} ({:.4f}) {:>6.3f} ({:.3f}) {:>9.1f} {:>11.1f} {:>6.1f} | "
        "{:>17.4f} {:>9.1f} {:>11.1f}{}\n",
        c.chamber, c.tau_s, c.tau_std_s, c.dead_time_s, c.dead_time_std_s, c.gain, c.gain_std,
        c.rmse_pa, c.robust_rms_pa, c.std_inflation, c.pure_lag_tau_s, c.pure_lag_rmse_pa,
        c.pure_lag_robust_rms_pa, c.converged ? "" : "  (not converged)");
  }
  bool creep = false;
  for (const auto& c : chambers) creep = creep || c.creep_fitted;
  if (creep) {
    s += "lag + slow creep model (fraction beta of the command through a second lag tau_slow):\n";
    s += fmt::format("{:>7} {:>8} {:>12} {:>10} {:>7} {:>7} {:>11}\n", "chamber", "tau_s",
                     "dead_time_s", "tau_slow_s", "beta", "gain", "robust_Pa");
    for (const auto& c : chambers) {
      if (!c.creep_fitted) continue;
      s += fmt::format("{:>7} {:>8.4f} {:>12.4f} {:>10.3f} {:>7.3f} {:>7.3f} {:>11.1f}\n", c.chamber,
                       c.creep_tau_s, c.creep_dead_time_s, c.creep_tau_slow_s, c.creep_fraction,
                       c.creep_gain, c.creep_robust_rms_pa);
    }
  }
  return s;
}

}  // namespace softmpc
