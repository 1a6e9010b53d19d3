#include "identification/residual_fit.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Cholesky>
#include <cmath>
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

void LoadResidualFitOptions(const YAML::Node& node, const std::string& source,
                            ResidualFitOptions* o) {
  StrictReader top(node, source);
  StrictReader r = top.Child("residual_fit");
  r.ReadChoice("features", {"polynomial", "fourier"}, &o->features);
  r.Read("degree", &o->degree, 1, 4);
  r.Read("fourier_features", &o->fourier_features, 1, 100000);
  r.Read("fourier_bandwidth", &o->fourier_bandwidth, Positive(1e6));
  r.Read("seed", &o->seed);
  r.Read("ridge", &o->ridge, NonNegative(1e12));
  r.Read("use_velocity", &o->use_velocity);
  r.ReadChoice("target", {"equation_error", "prediction_error"}, &o->target);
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
  top.Finish();
  std::string why;
  if (!o->IsValid(&why)) ThrowInvalid(source, "residual_fit." + why);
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

ResidualModel FitResidualToPrediction(const ArmModel& model, const std::vector<TimeSeriesLog>& logs,
                                      const ResidualFitOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("ResidualFitOptions: " + why);
  const int nq = model.nq(), nu = model.nu();
  const ResidualSamples eq = EquationErrorSamples(model, logs, options.smoothing, options.max_gap_s);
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
  ArmData data = model.MakeData();
  SimulationOptions sim;
  const double delta = 1e-3;  // N m, the finite-difference force
  int windows = 0;
  Eigen::VectorXd u(nu), x(2 * nq + nu);
  for (const auto& log : logs) {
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
                           [&](double, Eigen::VectorXd* out) { *out = d; });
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
        shape.Features(x, ws, false);
        const Eigen::VectorXd& phi = ws.phi;
        for (int f = 0; f < nf; ++f) {
          b.segment(f * nq, nq) += phi[f] * v;
          for (int g = 0; g < nf; ++g) G.block(f * nq, g * nq, nq, nq) += (phi[f] * phi[g]) * M;
        }
        ++windows;
      }
    }
  }
  if (windows * nq <= nt)
    throw std::invalid_argument(fmt::format(
        "FitResidualToPrediction: {} windows for {} weights (need more windows)", windows, nt));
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
