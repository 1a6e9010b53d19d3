#include "identification/residual_fit.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

#include "common/strict_reader.h"
#include "identification/simulation.h"
#include "model/actuation.h"
#include "model/arm_data.h"
#include "model/dynamics.h"

namespace softmpc {

bool ResidualFitOptions::IsValid(std::string* why) const {
  if (features != "polynomial" && features != "fourier")
    return *why = "features must be polynomial or fourier", false;
  if (degree < 1 || degree > 4) return *why = "degree must be in [1, 4]", false;
  if (fourier_features < 1 || fourier_features > 100000)
    return *why = "fourier_features must be in [1, 100000]", false;
  if (!(fourier_bandwidth > 0)) return *why = "fourier_bandwidth must be > 0", false;
  if (!(ridge >= 0)) return *why = "ridge must be >= 0", false;
  if (target != "equation_error" && target != "prediction_error")
    return *why = "target must be equation_error or prediction_error", false;
  if (!(window_s > 0)) return *why = "window_s must be > 0", false;
  if (!(stride_s > 0)) return *why = "stride_s must be > 0", false;
  if (!(min_input_scale > 0)) return *why = "min_input_scale must be > 0", false;
  if (!(max_gap_s >= 0)) return *why = "max_gap_s must be >= 0", false;
  return smoothing.IsValid(why);
}

namespace {

// The keys that shape the fitted function (a selection's candidates may set these).
void ReadShapeKeys(StrictReader& r, ResidualFitOptions* o) {
  r.ReadChoice("target", {"equation_error", "prediction_error"}, &o->target);
  r.ReadChoice("features", {"polynomial", "fourier"}, &o->features);
  r.Read("degree", &o->degree, 1, 4);
  r.Read("fourier_features", &o->fourier_features, 1, 100000);
  r.Read("fourier_bandwidth", &o->fourier_bandwidth, Positive(1e6));
  r.Read("seed", &o->seed);
  r.Read("ridge", &o->ridge, NonNegative(1e12));
  r.Read("use_velocity", &o->use_velocity);
}

}  // namespace

void LoadResidualFitOptions(const YAML::Node& node, const std::string& source,
                            ResidualFitOptions* o, ResidualSelectionOptions* selection) {
  StrictReader top(node, source);
  StrictReader r = top.Child("residual_fit");
  ReadShapeKeys(r, o);
  r.Read("window_s", &o->window_s, Positive(100.0));
  r.Read("stride_s", &o->stride_s, Positive(100.0));
  r.Read("min_input_scale", &o->min_input_scale, Positive(1e12));
  r.Read("max_gap_s", &o->max_gap_s, NonNegative(100.0));
  StrictReader s = r.Child("smoothing");
  s.Read("half_window_s", &o->smoothing.half_window_s, NonNegative(10.0));
  s.Read("min_half_samples", &o->smoothing.min_half_samples, 1, 1000);
  s.Read("degree", &o->smoothing.degree, 2, 10);
  s.Finish();
  r.Finish();
  std::string why;
  if (!o->IsValid(&why)) ThrowInvalid(source, "residual_fit." + why);
  ResidualSelectionOptions sel;
  StrictReader c = top.Child("selection");
  c.ReadChoice("method", {"none", "cv"}, &sel.method);
  c.Read("horizon_s", &sel.horizon_s, Positive(100.0));
  c.Read("stride_s", &sel.stride_s, Positive(100.0));
  const std::size_t n = c.ListSize("candidates", "a list of candidate option mappings");
  for (std::size_t i = 0; i < n; ++i) {
    StrictReader e = c.Entry("candidates", i);
    ResidualCandidate cand{"", *o};
    ReadShapeKeys(e, &cand.options);
    e.Finish();
    if (!cand.options.IsValid(&why)) e.Invalid(why);
    cand.label = DescribeResidualOptions(cand.options);
    sel.candidates.push_back(cand);
  }
  c.Finish();
  top.Finish();
  if (!sel.IsValid(&why)) ThrowInvalid(source, "selection." + why);
  if (selection) *selection = sel;
}

void ResidualSamples::Append(const ResidualSamples& other) {
  if (other.size() == 0) return;
  if (size() == 0) {
    *this = other;
    return;
  }
  Eigen::MatrixXd x2(x.rows() + other.x.rows(), x.cols()), r2(r.rows() + other.r.rows(), r.cols());
  x2 << x, other.x;
  r2 << r, other.r;
  x.swap(x2);
  r.swap(r2);
}

ResidualSamples EquationErrorSamples(const ArmModel& model, const std::vector<TimeSeriesLog>& logs,
                                     const SmoothingOptions& smoothing, double max_gap_s) {
  const int nq = model.nq(), nu = model.nu();
  ArmData data = model.MakeData();
  ResidualSamples all;
  all.x.resize(0, 2 * nq + nu);
  all.r.resize(0, nq);
  Eigen::VectorXd u(nu), f(nq);
  for (const auto& log : logs) {
    if (!log.has_q()) throw std::invalid_argument(log.source + ": a residual fit needs logged q");
    if (log.q.cols() != nq)
      throw std::invalid_argument(fmt::format("{}: {} q columns, the arm has nq = {}", log.source,
                                              log.q.cols(), nq));
    const Eigen::MatrixXd p = ActualChamberPressures(log, model.params());
    for (auto [b, e] : log.ContiguousPieces(max_gap_s)) {
      const int n = e - b;
      if (n < smoothing.degree + 2) continue;
      const SmoothedSignal s = SmoothDerivatives(log.time.segment(b, n), log.q.middleRows(b, n),
                                                 smoothing);
      ResidualSamples piece;
      piece.x.resize(n, 2 * nq + nu);
      piece.r.resize(n, nq);
      for (int k = 0; k < n; ++k) {
        const Eigen::VectorXd q = s.value.row(k).transpose(), dq = s.d1.row(k).transpose(),
                              ddq = s.d2.row(k).transpose();
        ChamberToPseudo(model, p.row(b + k).transpose(), u);
        Dynamics(model, data, q, dq);
        f.noalias() = data.B * ddq;
        f += data.c + data.g;
        f.noalias() += model.K() * q;
        f.noalias() += model.D() * dq;
        f.noalias() -= model.A() * u;
        piece.x.row(k) << q.transpose(), dq.transpose(), u.transpose();
        piece.r.row(k) = f.transpose();
      }
      all.Append(piece);
    }
  }
  return all;
}

namespace {

ResidualFeatures MakeFeatures(int nq, int nu, const ResidualFitOptions& options) {
  const int nz = 2 * nq + nu;
  ResidualFeatures features;
  features.type = options.features;
  if (options.features == "polynomial") {
    for (const auto& m : AllMonomials(nz, options.degree)) {
      bool velocity = false;
      for (int i : m) velocity = velocity || (i >= nq && i < 2 * nq);
      if (options.use_velocity || !velocity) features.monomials.push_back(m);
    }
  } else {
    std::mt19937_64 rng(options.seed);
    std::normal_distribution<double> normal(0.0, 1.0 / options.fourier_bandwidth);
    std::uniform_real_distribution<double> uniform(0.0, 2 * M_PI);
    features.omega.resize(options.fourier_features, nz);
    features.phase.resize(options.fourier_features);
    for (int k = 0; k < options.fourier_features; ++k) {
      for (int j = 0; j < nz; ++j) features.omega(k, j) = normal(rng);
      if (!options.use_velocity) features.omega.block(k, nq, 1, nq).setZero();
      features.phase[k] = uniform(rng);
    }
  }
  return features;
}

void InputScaling(const Eigen::MatrixXd& x, double min_scale, Eigen::VectorXd* offset,
                  Eigen::VectorXd* scale) {
  const int nz = static_cast<int>(x.cols());
  *offset = Eigen::VectorXd::Zero(nz);
  *scale = Eigen::VectorXd::Ones(nz);
  if (x.rows() == 0) return;
  *offset = x.colwise().mean().transpose();
  for (int j = 0; j < nz; ++j) {
    const double var = (x.col(j).array() - (*offset)[j]).square().mean();
    (*scale)[j] = std::max(std::sqrt(var), min_scale);
  }
}

}  // namespace

ResidualModel FitResidual(int nq, int nu, const ResidualSamples& samples,
                          const ResidualFitOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("ResidualFitOptions: " + why);
  const int nz = 2 * nq + nu, N = samples.size();
  if (samples.x.cols() != nz || samples.r.cols() != nq || samples.r.rows() != N)
    throw std::invalid_argument(fmt::format(
        "FitResidual: samples are {}×{} inputs and {}×{} targets; expected N×{} and N×{}",
        samples.x.rows(), samples.x.cols(), samples.r.rows(), samples.r.cols(), nz, nq));
  if (!samples.x.allFinite() || !samples.r.allFinite())
    throw std::invalid_argument("FitResidual: a sample is not finite");
  // Input scaling: mean and std over the samples.
  Eigen::VectorXd offset, scale;
  InputScaling(samples.x, options.min_input_scale, &offset, &scale);
  const ResidualFeatures features = MakeFeatures(nq, nu, options);
  const int nf = features.size();
  if (N <= nf)
    throw std::invalid_argument(fmt::format(
        "FitResidual: {} samples for {} features (need more samples than features)", N, nf));
  ResidualModel shape(nq, nu, features, offset, scale, Eigen::MatrixXd::Zero(nq, nf),
                      Eigen::VectorXd::Zero(nq));
  ResidualWorkspace ws = shape.MakeWorkspace();
  Eigen::MatrixXd Phi(N, nf);
  for (int k = 0; k < N; ++k) {
    shape.Features(samples.x.row(k).transpose(), ws, false);
    Phi.row(k) = ws.phi.transpose();
  }
  Eigen::MatrixXd G = Phi.transpose() * Phi;
  const double power = G.diagonal().mean();
  // The constant feature (polynomial: monomial []) carries the mean and is not penalised.
  for (int k = 0; k < nf; ++k) {
    const bool constant = options.features == "polynomial" && features.monomials[k].empty();
    if (!constant) G(k, k) += options.ridge * power;
  }
  Eigen::LDLT<Eigen::MatrixXd> ldlt(G);
  if (ldlt.info() != Eigen::Success)
    throw std::invalid_argument("FitResidual: the normal equations are singular (raise ridge)");
  const Eigen::MatrixXd W = ldlt.solve(Phi.transpose() * samples.r).transpose();  // nq × nf
  if (!W.allFinite())
    throw std::invalid_argument("FitResidual: the weights are not finite (raise ridge)");
  const Eigen::MatrixXd E = samples.r - Phi * W.transpose();
  Eigen::VectorXd std_nm(nq);
  for (int i = 0; i < nq; ++i) std_nm[i] = std::sqrt(E.col(i).squaredNorm() / (N - nf));
  return ResidualModel(nq, nu, features, offset, scale, W, std_nm);
}

namespace {

// The prediction-error windows of one log (FitResidualToPrediction): per window the start
// input x, M = Σ_j S_jᵀ S_j and v = Σ_j S_jᵀ e_j. Independent of the features and the ridge.
struct PredictionWindows {
  std::vector<Eigen::VectorXd> x, v;
  std::vector<Eigen::MatrixXd> M;
  void Append(const PredictionWindows& o) {
    x.insert(x.end(), o.x.begin(), o.x.end());
    v.insert(v.end(), o.v.begin(), o.v.end());
    M.insert(M.end(), o.M.begin(), o.M.end());
  }
};

PredictionWindows CollectPredictionWindows(const ArmModel& model, const TimeSeriesLog& log,
                                           const ResidualFitOptions& options) {
  const int nq = model.nq(), nu = model.nu();
  PredictionWindows out;
  ArmData data = model.MakeData();
  SimulationOptions sim;
  const double delta = 1e-3;  // N m, the finite-difference force
  Eigen::VectorXd u(nu), x(2 * nq + nu);
  const Eigen::MatrixXd p = ActualChamberPressures(log, model.params());
  for (auto [b0, e0] : log.ContiguousPieces(options.max_gap_s)) {
    if (e0 - b0 < options.smoothing.degree + 2) continue;
    const SmoothedSignal s = SmoothDerivatives(log.time.segment(b0, e0 - b0),
                                               log.q.middleRows(b0, e0 - b0), options.smoothing);
    double next_start = log.time[b0];
    for (int k0 = b0; k0 < e0; ++k0) {
      if (log.time[k0] + 1e-12 < next_start) continue;
      next_start = log.time[k0] + options.stride_s;
      int k1 = k0 + 1;
      while (k1 < e0 && log.time[k1] - log.time[k0] <= options.window_s + 1e-12) ++k1;
      if (k1 - k0 < 2) continue;
      const Eigen::VectorXd q0 = s.value.row(k0 - b0).transpose(),
                            dq0 = s.d1.row(k0 - b0).transpose();
      Eigen::MatrixXd qp, dqp;
      if (!SimulateArm(model, data, log.time, p, k0, k1, q0, dq0, sim, &qp, &dqp)) continue;
      const int n = k1 - k0;
      std::vector<Eigen::MatrixXd> S(n, Eigen::MatrixXd::Zero(nq, nq));
      bool ok = true;
      for (int i = 0; i < nq && ok; ++i) {
        Eigen::MatrixXd qi, dqi;
        const Eigen::VectorXd d = delta * Eigen::VectorXd::Unit(nq, i);
        ok = SimulateArm(model, data, log.time, p, k0, k1, q0, dq0, sim, &qi, &dqi,
                         [&](double, Eigen::VectorXd* o) { *o = d; });
        for (int j = 0; j < n && ok; ++j) S[j].col(i) = (qi.row(j) - qp.row(j)).transpose() / delta;
      }
      if (!ok) continue;
      Eigen::MatrixXd M = Eigen::MatrixXd::Zero(nq, nq);
      Eigen::VectorXd v = Eigen::VectorXd::Zero(nq);
      for (int j = 1; j < n; ++j) {
        M.noalias() += S[j].transpose() * S[j];
        v.noalias() += S[j].transpose() * (log.q.row(k0 + j) - qp.row(j)).transpose();
      }
      ChamberToPseudo(model, p.row(k0).transpose(), u);
      x << q0, dq0, u;
      out.x.push_back(x);
      out.M.push_back(M);
      out.v.push_back(v);
    }
  }
  return out;
}

void CheckLogs(const ArmModel& model, const std::vector<TimeSeriesLog>& logs) {
  for (const auto& log : logs) {
    if (!log.has_q()) throw std::invalid_argument(log.source + ": a residual fit needs logged q");
    if (log.q.cols() != model.nq())
      throw std::invalid_argument(fmt::format("{}: {} q columns, the arm has nq = {}", log.source,
                                              log.q.cols(), model.nq()));
  }
}

// The ridge fit of W to the windows (FitResidualToPrediction); scaling and std_nm from `eq`.
ResidualModel FitToWindows(const ArmModel& model, const PredictionWindows& windows,
                           const ResidualSamples& eq, const ResidualFitOptions& options) {
  const int nq = model.nq(), nu = model.nu();
  Eigen::VectorXd offset, scale;
  InputScaling(eq.x, options.min_input_scale, &offset, &scale);
  const ResidualFeatures features = MakeFeatures(nq, nu, options);
  const int nf = features.size(), nt = nq * nf;
  ResidualModel shape(nq, nu, features, offset, scale, Eigen::MatrixXd::Zero(nq, nf),
                      Eigen::VectorXd::Zero(nq));
  ResidualWorkspace ws = shape.MakeWorkspace();
  // Normal equations of θ = vec(W) (column-major: W(i, f) at i + nq f): per window k,
  // Σ_j ‖e_j − S_j W φ_k‖² = θᵀ (φφᵀ ⊗ M_k) θ − 2 θᵀ (φ ⊗ v_k) + const,
  // M_k = Σ_j S_jᵀ S_j, v_k = Σ_j S_jᵀ e_j.
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(nt, nt);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(nt);
  const int count = static_cast<int>(windows.x.size());
  for (int k = 0; k < count; ++k) {
    shape.Features(windows.x[k], ws, false);
    const Eigen::VectorXd& phi = ws.phi;
    const Eigen::MatrixXd& M = windows.M[k];
    for (int f = 0; f < nf; ++f) {
      b.segment(f * nq, nq) += phi[f] * windows.v[k];
      for (int g = 0; g < nf; ++g) G.block(f * nq, g * nq, nq, nq) += (phi[f] * phi[g]) * M;
    }
  }
  if (count * nq <= nt)
    throw std::invalid_argument(fmt::format(
        "FitResidualToPrediction: {} windows for {} weights (need more windows)", count, nt));
  const double power = G.diagonal().mean();
  for (int f = 0; f < nf; ++f) {
    const bool constant = options.features == "polynomial" && features.monomials[f].empty();
    if (!constant) G.diagonal().segment(f * nq, nq).array() += options.ridge * power;
  }
  Eigen::LDLT<Eigen::MatrixXd> ldlt(G);
  if (ldlt.info() != Eigen::Success)
    throw std::invalid_argument("FitResidualToPrediction: singular normal equations (raise ridge)");
  const Eigen::VectorXd theta = ldlt.solve(b);
  if (!theta.allFinite())
    throw std::invalid_argument("FitResidualToPrediction: the weights are not finite (raise ridge)");
  const Eigen::MatrixXd W = Eigen::Map<const Eigen::MatrixXd>(theta.data(), nq, nf);
  ResidualModel fitted(nq, nu, features, offset, scale, W, Eigen::VectorXd::Zero(nq));
  // The stated uncertainty: the equation-error scatter about the fitted force on these logs.
  const Eigen::VectorXd rms = ResidualRms(fitted, eq);
  const double dof = std::max(1.0, static_cast<double>(eq.size() - nf));
  return ResidualModel(nq, nu, features, offset, scale, W,
                       rms * std::sqrt(static_cast<double>(eq.size()) / dof));
}

}  // namespace

ResidualModel FitResidualToPrediction(const ArmModel& model, const std::vector<TimeSeriesLog>& logs,
                                      const ResidualFitOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("ResidualFitOptions: " + why);
  CheckLogs(model, logs);
  const ResidualSamples eq = EquationErrorSamples(model, logs, options.smoothing, options.max_gap_s);
  PredictionWindows windows;
  for (const auto& log : logs) windows.Append(CollectPredictionWindows(model, log, options));
  return FitToWindows(model, windows, eq, options);
}

ResidualModel FitResidualOn(const ArmModel& model, const std::vector<TimeSeriesLog>& logs,
                            const ResidualFitOptions& options) {
  if (options.target == "prediction_error") return FitResidualToPrediction(model, logs, options);
  return FitResidual(model.nq(), model.nu(),
                     EquationErrorSamples(model, logs, options.smoothing, options.max_gap_s),
                     options);
}

bool ResidualSelectionOptions::IsValid(std::string* why) const {
  if (method != "none" && method != "cv") return *why = "method must be none or cv", false;
  if (!(horizon_s > 0)) return *why = "horizon_s must be > 0", false;
  if (!(stride_s > 0)) return *why = "stride_s must be > 0", false;
  if (method == "cv" && candidates.empty())
    return *why = "candidates must not be empty with method cv", false;
  for (const auto& c : candidates)
    if (!c.options.IsValid(why)) return *why = "candidates." + *why, false;
  return true;
}

std::string DescribeResidualOptions(const ResidualFitOptions& o) {
  std::string f = o.features == "polynomial"
                      ? fmt::format("polynomial degree {}", o.degree)
                      : fmt::format("fourier {} bandwidth {:g} seed {}", o.fourier_features,
                                    o.fourier_bandwidth, o.seed);
  return fmt::format("{}, {}, {}, ridge {:g}", o.target, f,
                     o.use_velocity ? "inputs q, dq, u" : "inputs q, u", o.ridge);
}

ResidualSelection SelectResidualOptions(const ArmModel& model,
                                        const std::vector<TimeSeriesLog>& logs,
                                        const ResidualSelectionOptions& selection,
                                        const PredictionOptions& prediction,
                                        const std::function<void(const std::string&)>& progress) {
  std::string why;
  if (!selection.IsValid(&why)) throw std::invalid_argument("ResidualSelectionOptions: " + why);
  if (logs.size() < 2)
    throw std::invalid_argument(fmt::format(
        "SelectResidualOptions: leave-one-log-out needs at least 2 logs, got {}", logs.size()));
  if (selection.candidates.empty())
    throw std::invalid_argument("SelectResidualOptions: no candidate");
  CheckLogs(model, logs);
  const int L = static_cast<int>(logs.size());
  ResidualSelection out;
  for (const auto& log : logs) out.logs.push_back(log.source);
  PredictionOptions po = prediction;
  po.horizon_s = selection.horizon_s;
  po.stride_s = selection.stride_s;
  po.progress = {};
  // What does not depend on a candidate's features or ridge, once per log: the equation-error
  // samples and the prediction-error windows (the windows and smoothing are the candidates'
  // common base).
  const ResidualFitOptions& base = selection.candidates.front().options;
  std::vector<ResidualSamples> eq(L);
  std::vector<PredictionWindows> windows(L);
  bool any_prediction = false;
  for (const auto& c : selection.candidates) any_prediction |= c.options.target == "prediction_error";
  for (int i = 0; i < L; ++i) {
    eq[i] = EquationErrorSamples(model, {logs[i]}, base.smoothing, base.max_gap_s);
    if (any_prediction) windows[i] = CollectPredictionWindows(model, logs[i], base);
    if (progress) progress(fmt::format("selection: windows of {} of {} logs", i + 1, L));
  }
  auto pooled = [](double ss, int samples) { return samples ? std::sqrt(ss / samples) : 0.0; };
  {
    double ss = 0;
    int samples = 0;
    out.physics.label = "physics alone";
    for (int i = 0; i < L; ++i) {
      const PredictionError e = MultiStepPredictionError(model, nullptr, {logs[i]}, po);
      ss += e.rmse_rad * e.rmse_rad * e.samples;
      samples += e.samples;
      out.physics.windows += e.windows;
      out.physics.diverged += e.diverged;
    }
    out.physics.rmse_rad = pooled(ss, samples);
    out.physics.eligible = true;
  }
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t c = 0; c < selection.candidates.size(); ++c) {
    const ResidualFitOptions& o = selection.candidates[c].options;
    ResidualCandidateScore score;
    score.label = selection.candidates[c].label;
    double ss = 0;
    int samples = 0;
    for (int i = 0; i < L && score.failure.empty(); ++i) {
      ResidualSamples fit_eq;
      fit_eq.x.resize(0, eq[i].x.cols());
      fit_eq.r.resize(0, eq[i].r.cols());
      PredictionWindows fit_windows;
      for (int j = 0; j < L; ++j) {
        if (j == i) continue;
        fit_eq.Append(eq[j]);
        fit_windows.Append(windows[j]);
      }
      try {
        const ResidualModel r = o.target == "prediction_error"
                                    ? FitToWindows(model, fit_windows, fit_eq, o)
                                    : FitResidual(model.nq(), model.nu(), fit_eq, o);
        const PredictionError e = MultiStepPredictionError(model, &r, {logs[i]}, po);
        ss += e.rmse_rad * e.rmse_rad * e.samples;
        samples += e.samples;
        score.windows += e.windows;
        score.diverged += e.diverged;
      } catch (const std::invalid_argument& e) {
        score.failure = fmt::format("fold {} (without {}): {}", i, logs[i].source, e.what());
      }
    }
    score.rmse_rad = pooled(ss, samples);
    score.eligible = score.failure.empty() && score.diverged <= out.physics.diverged;
    if (score.eligible && score.rmse_rad < best) {
      best = score.rmse_rad;
      out.chosen = static_cast<int>(c);
    }
    if (progress)
      progress(fmt::format("selection: candidate {} of {}: {} rad", c + 1,
                           selection.candidates.size(), score.rmse_rad));
    out.scores.push_back(score);
  }
  return out;
}

Eigen::VectorXd ResidualRms(const ResidualModel& model, const ResidualSamples& samples) {
  const int nq = model.nq();
  Eigen::VectorXd ss = Eigen::VectorXd::Zero(nq), r(nq);
  ResidualWorkspace ws = model.MakeWorkspace();
  for (int k = 0; k < samples.size(); ++k) {
    const Eigen::VectorXd x = samples.x.row(k).transpose();
    model.Evaluate(x.head(nq), x.segment(nq, nq), x.tail(model.nu()), ws, r);
    ss += (samples.r.row(k).transpose() - r).cwiseAbs2();
  }
  return samples.size() ? Eigen::VectorXd((ss / samples.size()).cwiseSqrt()) : ss;
}

}  // namespace softmpc
