#include "identification/arm_fit.h"

#include <ceres/ceres.h>
#include <fmt/core.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>
#include <utility>
#include <stdexcept>
#include <type_traits>

#include "identification/internal/solver_log.h"
#include "identification/residual_correlation.h"
#include "identification/simulation.h"
#include "model/arm_data.h"
#include "model/dynamics.h"

namespace softmpc {

bool ArmFitOptions::IsValid(std::string* why) const {
  if (!smoothing.IsValid(why)) return false;
  if (!(window_s > 0)) return *why = "window_s must be > 0", false;
  if (!(max_gap_s >= 0)) return *why = "max_gap_s must be >= 0", false;
  if (!(correlation_lag_s >= 0)) return *why = "correlation_lag_s must be >= 0", false;
  if (min_window_samples < 2) return *why = "min_window_samples must be >= 2", false;
  if (!(max_step_s > 0)) return *why = "max_step_s must be > 0", false;
  if (!(continuity_weight >= 0)) return *why = "continuity_weight must be >= 0", false;
  if (!(fd_step > 0)) return *why = "fd_step must be > 0", false;
  if (max_iterations < 1) return *why = "max_iterations must be >= 1", false;
  if (num_threads < 1) return *why = "num_threads must be >= 1", false;
  if (!(prior_log_std >= 0) || !(prior_angle_std_rad >= 0))
    return *why = "prior std devs must be >= 0", false;
  if (relinearizations < 0) return *why = "relinearizations must be >= 0", false;
  if (!equation_error && !output_error)
    return *why = "at least one of equation_error, output_error must be on", false;
  return true;
}

namespace {

// A non-finite residual (a trial step that made the simulation blow up) is reported to Ceres as a
// failed evaluation, which it handles by shrinking the step.
template <typename T>
bool AllFinite(const T* r, int n) {
  using std::isfinite;
  for (int i = 0; i < n; ++i)
    if (!isfinite(r[i])) return false;
  return true;
}

// Arm structure the residuals need.
struct Structure {
  int nq = 0, nseg = 0, nc = 0;
  std::vector<int> section_segment;   // per section
  std::vector<double> section_scale;  // S_s of its segment
  std::vector<Eigen::Matrix<double, 2, 3>> C;  // nominal chamber directions
  std::vector<Eigen::Vector3d> column_norm;    // |column j of C_s|
};

// An nq × nq matrix per sample in one buffer (a MatrixXd per sample was an allocation each).
struct PerSampleMatrices {
  int nq = 0;
  std::vector<double> values;
  void Resize(int n, int size) { nq = size, values.assign(static_cast<size_t>(n) * nq * nq, 0.0); }
  Eigen::Map<const Eigen::MatrixXd> operator[](int k) const {
    return {values.data() + static_cast<size_t>(k) * nq * nq, nq, nq};
  }
  Eigen::Map<Eigen::MatrixXd> at(int k) {
    return {values.data() + static_cast<size_t>(k) * nq * nq, nq, nq};
  }
};

// One contiguous piece of one log with everything precomputed along the smoothed trajectory.
struct Track {
  Eigen::VectorXd t;
  Eigen::MatrixXd q, dq, p;                // measured q, q̇ (may be empty), pressures
  Eigen::MatrixXd qbar, dqbar, ddqbar, id; // reference trajectory and ID(q̄, q̄̇, q̄̈)
  PerSampleMatrices Binv, H, G;            // per sample
};

// Parameters in natural form, for one evaluation.
template <typename T>
struct Natural {
  std::vector<T> k, d, a;
  std::vector<Eigen::Matrix<T, 2, 3>> C;
};

template <typename T>
Natural<T> MakeNatural(const Structure& st, const T* k_log, const T* d_log, const T* a_log,
                       const T* psi, bool fit_angles) {
  using std::cos;
  using std::exp;
  using std::sin;
  Natural<T> n;
  n.k.resize(st.nseg), n.d.resize(st.nseg), n.a.resize(st.nseg), n.C.resize(st.nseg);
  for (int s = 0; s < st.nseg; ++s) {
    n.k[s] = exp(k_log[s]);
    n.d[s] = exp(d_log[s]);
    n.a[s] = exp(a_log[s]);
    for (int j = 0; j < 3; ++j) {
      if (fit_angles) {
        n.C[s](0, j) = st.column_norm[s][j] * cos(psi[3 * s + j]);
        n.C[s](1, j) = st.column_norm[s][j] * sin(psi[3 * s + j]);
      } else {
        n.C[s](0, j) = T(st.C[s](0, j));
        n.C[s](1, j) = T(st.C[s](1, j));
      }
    }
  }
  return n;
}

// F_θ(q, q̇, p) (nq).
template <typename T, typename Q, typename V, typename P>
void Force(const Structure& st, const Natural<T>& n, const Q& q, const V& v, const P& p, T* f) {
  for (int i = 0; i < st.nq / 2; ++i) {
    const int s = st.section_segment[i];
    const double S = st.section_scale[i];
    for (int r = 0; r < 2; ++r) {
      T act = T(0);
      for (int j = 0; j < 3; ++j) act += n.C[s](r, j) * p[3 * s + j];
      f[2 * i + r] = n.a[s] * act - S * n.k[s] * q[2 * i + r] - S * n.d[s] * v[2 * i + r];
    }
  }
}

// Equation error at one sample: W (ID(q̄, q̄̇, q̄̈) − F_θ(q̄, q̄̇, p)).
// One residual block per kEquationErrorChunk samples [b, e) (a block per sample cost Ceres
// about 1 kB each), nq residuals per sample in sample order.
constexpr int kEquationErrorChunk = 64;
struct EquationError {
  const Structure* st;
  const Track* tr;
  int b, e;
  const Eigen::VectorXd* scale;
  bool fit_angles;
  template <typename T>
  bool operator()(T const* const* x, T* r) const {
    Natural<T> n = MakeNatural(*st, x[0], x[1], x[2], x[3], fit_angles);
    std::vector<T> f(st->nq);
    Eigen::VectorXd q, v, p;
    for (int k = b; k < e; ++k) {
      q = tr->qbar.row(k).transpose(), v = tr->dqbar.row(k).transpose(),
      p = tr->p.row(k).transpose();
      Force(*st, n, q, v, p, f.data());
      for (int i = 0; i < st->nq; ++i) *r++ = (T(tr->id(k, i)) - f[i]) / (*scale)[i];
    }
    return true;
  }
};

// Output error of one multiple-shooting window [b, e), optionally continuity to the next.
struct WindowError {
  const Structure* st;
  const Track* tr;
  int b, e;
  double max_step;
  double w_q, w_dq;        // 1/σ
  bool use_dq;
  bool fit_angles;
  bool continuity;         // integrate to sample e and compare with the next window's state
  double w_cont_q, w_cont_dq;
  // When set (double evaluation only): q, q̇, q̈ of the simulation at samples b..e−1, row-wise
  // into rows [0, e − b) of three matrices (for re-linearisation).
  Eigen::MatrixXd *out_q = nullptr, *out_dq = nullptr, *out_ddq = nullptr;

  template <typename T>
  void Accel(const Natural<T>& n, int k, double w, const T* q, const T* v, T* a) const {
    const int nq = st->nq;
    std::vector<T> f(nq), rhs(nq);
    Eigen::VectorXd p = ((1 - w) * tr->p.row(k) + w * tr->p.row(k + 1)).transpose();
    std::vector<T> dq(nq), dv(nq);
    for (int i = 0; i < nq; ++i) {
      dq[i] = q[i] - ((1 - w) * tr->qbar(k, i) + w * tr->qbar(k + 1, i));
      dv[i] = v[i] - ((1 - w) * tr->dqbar(k, i) + w * tr->dqbar(k + 1, i));
    }
    Force(*st, n, q, v, p, f.data());
    for (int i = 0; i < nq; ++i) {
      T r = f[i] - ((1 - w) * tr->id(k, i) + w * tr->id(k + 1, i));
      for (int j = 0; j < nq; ++j) {
        r -= ((1 - w) * tr->H[k](i, j) + w * tr->H[k + 1](i, j)) * dq[j];
        r -= ((1 - w) * tr->G[k](i, j) + w * tr->G[k + 1](i, j)) * dv[j];
      }
      rhs[i] = r;
    }
    for (int i = 0; i < nq; ++i) {
      T acc = T((1 - w) * tr->ddqbar(k, i) + w * tr->ddqbar(k + 1, i));
      for (int j = 0; j < nq; ++j)
        acc += ((1 - w) * tr->Binv[k](i, j) + w * tr->Binv[k + 1](i, j)) * rhs[j];
      a[i] = acc;
    }
  }

  template <typename T>
  bool operator()(T const* const* x, T* r) const {
    const int nq = st->nq;
    Natural<T> n = MakeNatural(*st, x[0], x[1], x[2], x[3], fit_angles);
    std::vector<T> q(x[4], x[4] + nq), v(x[4] + nq, x[4] + 2 * nq);
    std::vector<T> k1q(nq), k1v(nq), k2q(nq), k2v(nq), k3q(nq), k3v(nq), k4q(nq), k4v(nq),
        qs(nq), vs(nq);
    int ri = 0;
    auto emit = [&](int k) {
      for (int i = 0; i < nq; ++i) r[ri++] = (q[i] - tr->q(k, i)) * w_q;
      if (use_dq)
        for (int i = 0; i < nq; ++i) r[ri++] = (v[i] - tr->dq(k, i)) * w_dq;
      if constexpr (std::is_same_v<T, double>) {
        if (out_q) {
          std::vector<double> a(nq);
          if (k + 1 < static_cast<int>(tr->t.size())) Accel(n, k, 0.0, q.data(), v.data(), a.data());
          else Accel(n, k - 1, 1.0, q.data(), v.data(), a.data());
          for (int i = 0; i < nq; ++i)
            (*out_q)(k - b, i) = q[i], (*out_dq)(k - b, i) = v[i], (*out_ddq)(k - b, i) = a[i];
        }
      }
    };
    emit(b);
    const int last = continuity ? e : e - 1;
    for (int k = b; k < last; ++k) {
      const double span = tr->t[k + 1] - tr->t[k];
      const int steps = std::max(1, static_cast<int>(std::ceil(span / max_step - 1e-9)));
      const double h = span / steps;
      for (int s = 0; s < steps; ++s) {
        const double w0 = s / double(steps), wm = (s + 0.5) / steps, w1 = (s + 1.0) / steps;
        k1q = v;
        Accel(n, k, w0, q.data(), v.data(), k1v.data());
        for (int i = 0; i < nq; ++i) qs[i] = q[i] + 0.5 * h * k1q[i], vs[i] = v[i] + 0.5 * h * k1v[i];
        k2q = vs;
        Accel(n, k, wm, qs.data(), vs.data(), k2v.data());
        for (int i = 0; i < nq; ++i) qs[i] = q[i] + 0.5 * h * k2q[i], vs[i] = v[i] + 0.5 * h * k2v[i];
        k3q = vs;
        Accel(n, k, wm, qs.data(), vs.data(), k3v.data());
        for (int i = 0; i < nq; ++i) qs[i] = q[i] + h * k3q[i], vs[i] = v[i] + h * k3v[i];
        k4q = vs;
        Accel(n, k, w1, qs.data(), vs.data(), k4v.data());
        for (int i = 0; i < nq; ++i) {
          q[i] += h / 6 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i]);
          v[i] += h / 6 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
        }
      }
      if (k + 1 < e) emit(k + 1);
    }
    if (continuity) {
      for (int i = 0; i < nq; ++i) r[ri++] = (q[i] - x[5][i]) * w_cont_q;
      for (int i = 0; i < nq; ++i) r[ri++] = (v[i] - x[5][nq + i]) * w_cont_dq;
    }
    return AllFinite(r, ri);
  }
};

// (x − x₀)/σ for one parameter block.
struct PriorError {
  std::vector<double> center;
  double inv_sigma;
  template <typename T>
  bool operator()(T const* const* x, T* r) const {
    for (size_t i = 0; i < center.size(); ++i) r[i] = (x[0][i] - center[i]) * inv_sigma;
    return true;
  }
};

Structure MakeStructure(const ArmModel& model) {
  Structure st;
  st.nq = model.nq();
  st.nseg = model.num_segments();
  st.nc = model.num_chambers();
  for (int i = 0; i < model.num_sections(); ++i) {
    int s = model.segment_of_section(i);
    st.section_segment.push_back(s);
    st.section_scale.push_back(model.params().segments[s].sections);
  }
  for (const auto& sp : model.params().segments) {
    st.C.push_back(sp.chamber_directions);
    st.column_norm.push_back(sp.chamber_directions.colwise().norm().transpose());
  }
  return st;
}

// ID(q, q̇, q̈) = B(q) q̈ + c(q, q̇) + g(q).
Eigen::VectorXd InverseDynamics(const ArmModel& model, ArmData& data, const Eigen::VectorXd& q,
                                const Eigen::VectorXd& dq, const Eigen::VectorXd& ddq) {
  Dynamics(model, data, q, dq);
  return data.B * ddq + data.c + data.g;
}

// ID(q̄, q̄̇, q̄̈), B(q̄)⁻¹ and H = ∂ID/∂q, G = ∂ID/∂q̇ along the track's reference trajectory.
void Linearize(const ArmModel& model, ArmData& data, const ArmFitOptions& options,
               Track* track) {
  Track& tr = *track;
  const int n = static_cast<int>(tr.t.size()), nq = model.nq();
  tr.id.resize(n, nq);
  tr.Binv.Resize(n, nq), tr.H.Resize(n, nq), tr.G.Resize(n, nq);
  const double h = options.fd_step;
  for (int k = 0; k < n; ++k) {
    if (options.progress && k > 0 && k % 20000 == 0)
      options.progress(fmt::format("linearising: sample {} of {}", k, n));
    Eigen::VectorXd q = tr.qbar.row(k).transpose(), v = tr.dqbar.row(k).transpose(),
                    a = tr.ddqbar.row(k).transpose();
    tr.id.row(k) = InverseDynamics(model, data, q, v, a).transpose();
    tr.Binv.at(k) = data.B.inverse();
    for (int j = 0; j < nq; ++j) {
      Eigen::VectorXd qp = q, qm = q, vp = v, vm = v;
      qp[j] += h, qm[j] -= h, vp[j] += h, vm[j] -= h;
      tr.H.at(k).col(j) = (InverseDynamics(model, data, qp, v, a) -
                           InverseDynamics(model, data, qm, v, a)) / (2 * h);
      tr.G.at(k).col(j) = (InverseDynamics(model, data, q, vp, a) -
                           InverseDynamics(model, data, q, vm, a)) / (2 * h);
    }
  }
}

Track MakeTrack(const ArmModel& model, ArmData& data, const TimeSeriesLog& log,
                const Eigen::MatrixXd& pressures, int b, int e, const ArmFitOptions& options,
                bool use_dq) {
  const int n = e - b;
  Track tr;
  tr.t = log.time.segment(b, n);
  tr.q = log.q.middleRows(b, n);
  if (use_dq) tr.dq = log.dq.middleRows(b, n);
  tr.p = pressures.middleRows(b, n);
  SmoothedSignal sq = SmoothDerivatives(tr.t, tr.q, options.smoothing);
  tr.qbar = sq.value;
  if (use_dq) {
    SmoothedSignal sv = SmoothDerivatives(tr.t, tr.dq, options.smoothing);
    tr.dqbar = sv.value;
    tr.ddqbar = sv.d1;
  } else {
    tr.dqbar = sq.d1;
    tr.ddqbar = sq.d2;
  }
  Linearize(model, data, options, &tr);
  return tr;
}

struct Blocks {
  std::vector<double> k_log, d_log, a_log, psi;
};

// Adds the priors around `nominal` (the blocks' values at the call) and the constant blocks;
// returns the number of prior residuals.
int ConfigureBlocks(ceres::Problem& problem, Blocks& x, const Blocks& nominal,
                    const ArmFitOptions& o) {
  int m = 0;
  auto prior = [&](std::vector<double>& block, const std::vector<double>& center, double sigma,
                   bool fitted) {
    if (!fitted || !(sigma > 0)) return;
    auto* cost = new ceres::DynamicAutoDiffCostFunction<PriorError, 16>(
        new PriorError{center, 1.0 / sigma});
    cost->AddParameterBlock(static_cast<int>(block.size()));
    cost->SetNumResiduals(static_cast<int>(block.size()));
    problem.AddResidualBlock(cost, nullptr, block.data());
    m += static_cast<int>(block.size());
  };
  prior(x.k_log, nominal.k_log, o.prior_log_std, o.fit_stiffness);
  prior(x.d_log, nominal.d_log, o.prior_log_std, o.fit_damping);
  prior(x.a_log, nominal.a_log, o.prior_log_std, o.fit_actuation);
  prior(x.psi, nominal.psi, o.prior_angle_std_rad, o.fit_chamber_directions);
  if (!o.fit_stiffness) problem.SetParameterBlockConstant(x.k_log.data());
  if (!o.fit_damping) problem.SetParameterBlockConstant(x.d_log.data());
  if (!o.fit_actuation) problem.SetParameterBlockConstant(x.a_log.data());
  if (!o.fit_chamber_directions) problem.SetParameterBlockConstant(x.psi.data());
  return m;
}

ArmParams ToParams(const ArmParams& nominal, const Structure& st, const Blocks& x, bool angles) {
  ArmParams p = nominal;
  for (int s = 0; s < st.nseg; ++s) {
    p.segments[s].stiffness_nm_per_rad = std::exp(x.k_log[s]);
    p.segments[s].damping_nms_per_rad = std::exp(x.d_log[s]);
    p.segments[s].actuation_gain_nm_per_pa = std::exp(x.a_log[s]);
    if (angles)
      for (int j = 0; j < 3; ++j) {
        p.segments[s].chamber_directions(0, j) = st.column_norm[s][j] * std::cos(x.psi[3 * s + j]);
        p.segments[s].chamber_directions(1, j) = st.column_norm[s][j] * std::sin(x.psi[3 * s + j]);
      }
  }
  return p;
}

template <typename Functor>
ceres::DynamicAutoDiffCostFunction<Functor, 16>* MakeCost(Functor* f, const Structure& st,
                                                          int extra_states, int residuals) {
  auto* cost = new ceres::DynamicAutoDiffCostFunction<Functor, 16>(f);
  cost->AddParameterBlock(st.nseg);
  cost->AddParameterBlock(st.nseg);
  cost->AddParameterBlock(st.nseg);
  cost->AddParameterBlock(3 * st.nseg);
  for (int i = 0; i < extra_states; ++i) cost->AddParameterBlock(2 * st.nq);
  cost->SetNumResiduals(residuals);
  return cost;
}

// Every 20 iterations of a solve, a progress line naming the stage.
class ProgressCallback final : public ceres::IterationCallback {
 public:
  ProgressCallback(const ArmFitOptions& o, std::string stage) : o_(o), stage_(std::move(stage)) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (o_.progress && s.iteration > 0 && s.iteration % 20 == 0)
      o_.progress(fmt::format("{}: iteration {} of at most {}, cost {:.4g}", stage_, s.iteration,
                              o_.max_iterations, s.cost));
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const ArmFitOptions& o_;
  std::string stage_;
};

ceres::Solver::Options SolverOptions(const ArmFitOptions& o, ceres::LinearSolverType type,
                                     ProgressCallback* progress = nullptr) {
  ceres::Solver::Options so;
  if (progress && o.progress) so.callbacks.push_back(progress);
  so.max_num_iterations = o.max_iterations;
  so.linear_solver_type = type;
  so.num_threads = o.num_threads;
  so.function_tolerance = o.function_tolerance;
  so.parameter_tolerance = o.parameter_tolerance;
  so.gradient_tolerance = o.gradient_tolerance;
  return so;
}

// The logs cut into tracks, and the noise levels the output error is weighted by.
struct TrackSet {
  std::vector<Track> tracks;
  bool use_dq = false;     // every log has q̇ and options.use_logged_dq: q̇ is fitted too
  double q_noise = 0;      // σ_q, rad (RMS of the smoothing residuals)
  double dq_noise = 1;     // σ_q̇, rad/s (1 when q̇ is not fitted)
};

// Every contiguous piece of every log long enough to smooth, linearised along its smoothed
// trajectory. All logs are checked before any is smoothed, so a bad one fails at once.
TrackSet BuildTracks(const ArmModel& model, ArmData& data, const ArmParams& nominal,
                     const std::vector<TimeSeriesLog>& logs, const ArmFitOptions& options) {
  TrackSet ts;
  double ss_q = 0, ss_dq = 0;
  long n_q = 0, n_dq = 0;
  bool all_dq = true;
  for (const auto& log : logs) {
    if (!log.has_q()) throw std::invalid_argument(log.source + ": arm fit needs logged q");
    if (log.q.cols() != model.nq())
      throw std::invalid_argument(fmt::format("{}: {} q columns, the arm has nq = {}", log.source,
                                              log.q.cols(), model.nq()));
    all_dq = all_dq && log.has_dq() && options.use_logged_dq;
  }
  for (const auto& log : logs) {
    if (options.progress)
      options.progress(fmt::format("smoothing and linearising {} ({} samples)", log.source,
                                   log.size()));
    Eigen::MatrixXd p = ActualChamberPressures(log, nominal);
    for (auto [b, e] : log.ContiguousPieces(options.max_gap_s)) {
      if (e - b < std::max(options.min_window_samples, options.smoothing.degree + 2)) continue;
      ts.tracks.push_back(MakeTrack(model, data, log, p, b, e, options, all_dq));
      const Track& tr = ts.tracks.back();
      ss_q += (tr.q - tr.qbar).squaredNorm();
      n_q += tr.q.size();
      if (all_dq) ss_dq += (tr.dq - tr.dqbar).squaredNorm(), n_dq += tr.dq.size();
    }
  }
  if (ts.tracks.empty())
    throw std::invalid_argument(fmt::format(
        "no log piece to fit: every piece between gaps longer than max_gap_s = {:g} s has fewer "
        "than {} samples",
        options.max_gap_s, std::max(options.min_window_samples, options.smoothing.degree + 2)));
  ts.use_dq = all_dq;
  ts.q_noise = std::max(1e-7, std::sqrt(ss_q / n_q));
  ts.dq_noise = all_dq ? std::max(1e-6, std::sqrt(ss_dq / n_dq)) : 1.0;
  return ts;
}

// The nominal arm as parameter blocks: log k, log d, log a (d floored so its log is finite)
// and the chamber angles.
Blocks NominalBlocks(const ArmParams& nominal) {
  Blocks x;
  for (const auto& sp : nominal.segments) {
    x.k_log.push_back(std::log(sp.stiffness_nm_per_rad));
    x.d_log.push_back(std::log(std::max(sp.damping_nms_per_rad, 1e-9)));
    x.a_log.push_back(std::log(sp.actuation_gain_nm_per_pa));
    for (int j = 0; j < 3; ++j)
      x.psi.push_back(std::atan2(sp.chamber_directions(1, j), sp.chamber_directions(0, j)));
  }
  return x;
}

// A solve's outcome as the fit's (the last solve decides), and its line in `notes`.
void RecordSolve(const std::string& stage, const ceres::Solver::Summary& summary,
                 ArmFitResult* result, std::vector<std::string>* notes) {
  result->converged = summary.termination_type == ceres::CONVERGENCE;
  result->usable = summary.IsSolutionUsable();
  const std::string line = stage + ": " + DescribeSolve(summary);
  notes->push_back(line);
  result->failure = result->usable ? "" : line;
}

// W of the equation error: the RMS of each ID component over all samples, so every
// coordinate weighs alike.
Eigen::VectorXd EquationErrorScale(const Structure& st, const std::vector<Track>& tracks) {
  Eigen::VectorXd scale = Eigen::VectorXd::Zero(st.nq);
  long count = 0;
  for (const auto& tr : tracks) {
    scale += tr.id.colwise().squaredNorm().transpose();
    count += tr.id.rows();
  }
  scale = (scale / count).cwiseSqrt().cwiseMax(1e-12);
  return scale;
}

// One equation-error residual block per sample of every track; returns the residual count.
int AddEquationErrors(ceres::Problem& problem, const Structure& st,
                      const std::vector<Track>& tracks, const Eigen::VectorXd& scale,
                      bool fit_angles, Blocks& x) {
  int m = 0;
  for (const auto& tr : tracks)
    for (int b = 0; b < tr.t.size(); b += kEquationErrorChunk) {
      const int e = std::min<int>(b + kEquationErrorChunk, static_cast<int>(tr.t.size()));
      auto* f = new EquationError{&st, &tr, b, e, &scale, fit_angles};
      problem.AddResidualBlock(MakeCost(f, st, 0, (e - b) * st.nq), nullptr, x.k_log.data(),
                               x.d_log.data(), x.a_log.data(), x.psi.data());
      m += (e - b) * st.nq;
    }
  return m;
}

// Stage 1: equation error from `x` (the nominal arm), which it replaces by the fit; the Ceres
// report goes to `notes`.
void FitEquationError(const Structure& st, const std::vector<Track>& tracks,
                      const Eigen::VectorXd& scale, const Blocks& x_nominal,
                      const ArmFitOptions& options, Blocks* x, ArmFitResult* result,
                      std::vector<std::string>* notes) {
  ceres::Problem problem;
  AddEquationErrors(problem, st, tracks, scale, options.fit_chamber_directions, *x);
  ConfigureBlocks(problem, *x, x_nominal, options);
  ceres::Solver::Summary summary;
  if (options.progress) options.progress("equation-error fit");
  ProgressCallback progress(options, "equation error");
  ceres::Solve(SolverOptions(options, ceres::DENSE_QR, &progress), &problem, &summary);
  RecordSolve("equation error", summary, result, notes);
}

// The multiple-shooting windows [b, e) of a track: consecutive, at least window_s and
// min_window_samples long; a short rest at the end joins the last window.
std::vector<std::pair<int, int>> CutWindows(const Track& tr, const ArmFitOptions& options) {
  const int n = static_cast<int>(tr.t.size());
  std::vector<std::pair<int, int>> windows;
  for (int b = 0; b < n;) {
    int e = b + 1;
    while (e < n && (tr.t[e] - tr.t[b] < options.window_s - 1e-12 ||
                     e - b < options.min_window_samples))
      ++e;
    if (e - b < options.min_window_samples) {  // only at the end of the track
      if (!windows.empty()) windows.back().second = e;
      else windows.emplace_back(b, e);
      break;
    }
    windows.emplace_back(b, e);
    b = e;
  }
  return windows;
}

// A stage-2 window: its functor (owned by the problem) and the parameter blocks it reads.
struct ShotWindow {
  const WindowError* error;
  std::vector<double*> blocks;
  ceres::CostFunction* cost = nullptr;  // owned by the problem
};

// Stage 2's residuals: one block per window, each with its own initial state (kept in
// `states`, started on the smoothed trajectory) and, with continuity, the next window's.
std::vector<ShotWindow> AddWindowErrors(ceres::Problem& problem, const Structure& st,
                                        const TrackSet& ts, const ArmFitOptions& options,
                                        Blocks& x,
                                        std::vector<std::unique_ptr<std::vector<double>>>* states,
                                        ArmFitResult* result) {
  std::vector<ShotWindow> shots;
  for (const auto& tr : ts.tracks) {
    const int n = static_cast<int>(tr.t.size());
    const std::vector<std::pair<int, int>> windows = CutWindows(tr, options);
    const size_t first_state = states->size();
    for (auto [b, e] : windows) {
      auto s = std::make_unique<std::vector<double>>(2 * st.nq);
      for (int i = 0; i < st.nq; ++i) (*s)[i] = tr.qbar(b, i), (*s)[st.nq + i] = tr.dqbar(b, i);
      states->push_back(std::move(s));
    }
    const double dt_typ = (tr.t[n - 1] - tr.t[0]) / (n - 1);
    for (size_t w = 0; w < windows.size(); ++w) {
      auto [b, e] = windows[w];
      const bool cont = options.continuity_weight > 0 && w + 1 < windows.size();
      auto* f = new WindowError{&st, &tr, b, e, options.max_step_s, 1.0 / ts.q_noise,
                                1.0 / ts.dq_noise, ts.use_dq, options.fit_chamber_directions,
                                cont, options.continuity_weight / ts.q_noise,
                                options.continuity_weight * dt_typ / ts.q_noise};
      const int per_sample = ts.use_dq ? 2 * st.nq : st.nq;
      const int m = (e - b) * per_sample + (cont ? 2 * st.nq : 0);
      std::vector<double*> blocks = {x.k_log.data(), x.d_log.data(), x.a_log.data(),
                                     x.psi.data(), (*states)[first_state + w]->data()};
      if (cont) blocks.push_back((*states)[first_state + w + 1]->data());
      ceres::CostFunction* cost = MakeCost(f, st, cont ? 2 : 1, m);
      problem.AddResidualBlock(cost, nullptr, blocks);
      shots.push_back({f, blocks, cost});
      result->residuals += m;
      ++result->windows;
    }
  }
  return shots;
}

// Re-linearises about the fitted simulation (a smooth state estimate) instead of the smoothed
// data, so the linearisation error vanishes as the fit converges.
void RelinearizeAboutFit(const ArmModel& model, ArmData& data,
                         const std::vector<ShotWindow>& shots, const ArmFitOptions& options,
                         std::vector<Track>* tracks) {
  const int nq = model.nq();
  for (const auto& [f, blocks, cost] : shots) {
    WindowError g = *f;
    g.continuity = false;
    Track& tr = *const_cast<Track*>(f->tr);
    const int m = g.e - g.b;
    Eigen::MatrixXd Q(m, nq), V(m, nq), A(m, nq);
    g.out_q = &Q, g.out_dq = &V, g.out_ddq = &A;
    std::vector<double> r(m * (g.use_dq ? 2 : 1) * nq);
    std::vector<const double*> xs(blocks.begin(), blocks.end());
    g(xs.data(), r.data());
    // Keep the smoothed reference where the fitted simulation strays from the data.
    if (!Q.allFinite() || !V.allFinite() || !A.allFinite() ||
        (Q - tr.q.middleRows(g.b, m)).cwiseAbs().maxCoeff() >
            options.relinearize_max_deviation_rad)
      continue;
    tr.qbar.middleRows(g.b, m) = Q;
    tr.dqbar.middleRows(g.b, m) = V;
    tr.ddqbar.middleRows(g.b, m) = A;
  }
  for (auto& tr : *tracks) Linearize(model, data, options, &tr);
}

// Stage 2's solves: the first linearised about the smoothed data, then `relinearizations`
// more, each about the previous fit's simulation (stops early on an unusable solve); the Ceres
// reports go to `notes`.
void FitOutputError(ceres::Problem& problem, const ArmModel& model, ArmData& data,
                    const std::vector<ShotWindow>& shots, const ArmFitOptions& options,
                    std::vector<Track>* tracks, ArmFitResult* result,
                    std::vector<std::string>* notes) {
  const ceres::LinearSolverType solver =
      options.continuity_weight > 0 ? ceres::SPARSE_NORMAL_CHOLESKY : ceres::DENSE_SCHUR;
  for (int it = 0;; ++it) {
    ceres::Solver::Summary summary;
    const std::string stage = fmt::format("output error (linearisation {})", it);
    if (options.progress)
      options.progress(fmt::format("output error, linearisation {} of {} ({} windows)", it + 1,
                                   options.relinearizations + 1, shots.size()));
    ProgressCallback progress(options, stage);
    ceres::Solve(SolverOptions(options, solver, &progress), &problem, &summary);
    RecordSolve(stage, summary, result, notes);
    if (it == options.relinearizations || !result->usable) break;
    if (options.progress) options.progress("re-linearising about the fit");
    RelinearizeAboutFit(model, data, shots, options, tracks);
  }
}

// Unweighted q residual RMS (q entries only) at the solution, and from the same residuals
// the variance factor for their correlation.
void MeasureOutputError(const Structure& st, const std::vector<ShotWindow>& shots,
                        const ArmFitOptions& options, ArmFitResult* result) {
  double ss = 0, span = 0;
  long cnt = 0, intervals = 0;
  int max_window = 0;
  std::vector<Eigen::VectorXd> corr_series;
  for (const auto& [f, blocks, cost] : shots) {
    WindowError g = *f;
    g.w_q = 1, g.w_dq = 0, g.continuity = false;
    const int per_sample = g.use_dq ? 2 * st.nq : st.nq;
    std::vector<double> r((g.e - g.b) * per_sample);
    std::vector<const double*> xs(blocks.begin(), blocks.end());
    g(xs.data(), r.data());
    for (int k = 0; k < g.e - g.b; ++k)
      for (int i = 0; i < st.nq; ++i, ++cnt) ss += r[k * per_sample + i] * r[k * per_sample + i];
    for (int i = 0; i < st.nq; ++i) {
      Eigen::VectorXd series(g.e - g.b);
      for (int k = 0; k < g.e - g.b; ++k) series[k] = r[k * per_sample + i];
      corr_series.push_back(std::move(series));
    }
    max_window = std::max(max_window, g.e - g.b);
    span += g.tr->t[g.e - 1] - g.tr->t[g.b];
    intervals += g.e - g.b - 1;
  }
  result->output_error_rms = cnt ? std::sqrt(ss / cnt) : 0;
  if (options.correlation_lag_s > 0 && intervals > 0) {
    const int lags = std::min(max_window - 1, static_cast<int>(std::lround(
                                                  options.correlation_lag_s / (span / intervals))));
    result->std_inflation = CorrelationInflation(corr_series, lags);
  }
}

// Std devs of the log-parameters and the angles (zero for a fixed block or without a
// covariance).
struct BlockStds {
  Eigen::VectorXd k_log, d_log, a_log, psi;
};

// Per segment estimates in natural units: σ_x = x σ_log x for k, d, a.
void FillSegmentEstimates(const Blocks& x, const BlockStds& stds,
                          std::vector<SegmentEstimate>* segments) {
  for (size_t s = 0; s < segments->size(); ++s) {
    auto& e = (*segments)[s];
    e.stiffness = std::exp(x.k_log[s]), e.stiffness_std = e.stiffness * stds.k_log[s];
    e.damping = std::exp(x.d_log[s]), e.damping_std = e.damping * stds.d_log[s];
    e.gain = std::exp(x.a_log[s]), e.gain_std = e.gain * stds.a_log[s];
    for (int j = 0; j < 3; ++j)
      e.angles_rad[j] = x.psi[3 * s + j], e.angles_std_rad[j] = stds.psi[3 * s + j];
  }
}

// (JᵀJ)⁻¹ of the free parameter blocks of stage 2 without continuity residuals, window by
// window: J = [J_θ J_x] with the window states' columns J_x block diagonal, so the parameters'
// block of the inverse is S⁻¹, S = Σ_w (J_θwᵀJ_θw − J_θwᵀJ_xw (J_xwᵀJ_xw)⁻¹ J_xwᵀJ_θw) + the
// priors' 1/σ². The same matrix ceres::Covariance (SPARSE_QR) computes, in memory of one window
// instead of a QR factor of the whole Jacobian (which doubled the fit's peak memory). Returns
// false (no covariance) for a singular window or S.
bool SchurCovariance(const Structure& st, const std::vector<ShotWindow>& shots, const Blocks& x,
                     const ArmFitOptions& options, BlockStds* var) {
  struct Free {
    int block, size, offset;  // parameter block index in a window's cost, its size, column
    double prior;             // 1/σ² of its prior (0: none)
  };
  std::vector<Free> free;
  int np = 0;
  auto add = [&](int block, int size, bool fitted, double prior_std) {
    if (!fitted) return;
    free.push_back({block, size, np, prior_std > 0 ? 1.0 / (prior_std * prior_std) : 0.0});
    np += size;
  };
  add(0, st.nseg, options.fit_stiffness, options.prior_log_std);
  add(1, st.nseg, options.fit_damping, options.prior_log_std);
  add(2, st.nseg, options.fit_actuation, options.prior_log_std);
  add(3, 3 * st.nseg, options.fit_chamber_directions, options.prior_angle_std_rad);
  if (np == 0) return false;
  const int ns = 2 * st.nq;
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(np, np);
  Eigen::VectorXd r;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> jb[5];
  Eigen::MatrixXd Jp, Js;
  for (const ShotWindow& shot : shots) {
    const int m = shot.cost->num_residuals();
    r.resize(m);
    double* jac[5] = {nullptr, nullptr, nullptr, nullptr, nullptr};
    for (const Free& f : free) jb[f.block].resize(m, f.size), jac[f.block] = jb[f.block].data();
    jb[4].resize(m, ns);
    jac[4] = jb[4].data();
    std::vector<const double*> params(shot.blocks.begin(), shot.blocks.end());
    if (!shot.cost->Evaluate(params.data(), r.data(), jac) || !r.allFinite()) return false;
    Jp.resize(m, np);
    for (const Free& f : free) Jp.middleCols(f.offset, f.size) = jb[f.block];
    Js = jb[4];
    if (!Jp.allFinite() || !Js.allFinite()) return false;
    const Eigen::MatrixXd Hss = Js.transpose() * Js, Hsp = Js.transpose() * Jp;
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(Hss);
    if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 1e-14 * ldlt.vectorD().maxCoeff()))
      return false;
    S.noalias() += Jp.transpose() * Jp;
    S.noalias() -= Hsp.transpose() * ldlt.solve(Hsp);
  }
  for (const Free& f : free)
    S.diagonal().segment(f.offset, f.size).array() += f.prior;
  S = 0.5 * (S + S.transpose());
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(S);
  if (eig.info() != Eigen::Success) return false;
  const Eigen::VectorXd& l = eig.eigenvalues();
  if (!(l.minCoeff() > 0) || !(std::sqrt(l.minCoeff() / l.maxCoeff()) >= 1e-14)) return false;
  const Eigen::MatrixXd cov =
      eig.eigenvectors() * l.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
  Eigen::VectorXd* out[4] = {&var->k_log, &var->d_log, &var->a_log, &var->psi};
  for (const Free& f : free) *out[f.block] = cov.diagonal().segment(f.offset, f.size);
  (void)x;
  return true;
}

// The uncertainty of the last stage's solution: ceres::Covariance of the free blocks of its
// problem (SchurCovariance for stage 2 without continuity), scaled by σ̂² = 2·cost/(m − n) and result->std_inflation, into result->segments
// with the estimates. A failed covariance is said in `notes`.
void EstimateUncertainty(ceres::Problem& problem, const Structure& st, const Blocks& x,
                         const ArmFitOptions& options, const std::vector<ShotWindow>* shots,
                         ArmFitResult* result, std::vector<std::string>* notes) {
  result->segments.resize(st.nseg);
  if (!result->usable) {  // no solution to be uncertain about (and SuiteSparse would complain)
    const BlockStds none{Eigen::VectorXd::Zero(st.nseg), Eigen::VectorXd::Zero(st.nseg),
                         Eigen::VectorXd::Zero(st.nseg), Eigen::VectorXd::Zero(3 * st.nseg)};
    FillSegmentEstimates(x, none, &result->segments);
    notes->push_back("covariance: not computed (the last solve failed)");
    return;
  }
  std::vector<const double*> free;
  if (options.fit_stiffness) free.push_back(x.k_log.data());
  if (options.fit_damping) free.push_back(x.d_log.data());
  if (options.fit_actuation) free.push_back(x.a_log.data());
  if (options.fit_chamber_directions) free.push_back(x.psi.data());
  double cost = 0;
  problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
  const int n_free = problem.NumParameters() -
                     (options.fit_stiffness ? 0 : st.nseg) - (options.fit_damping ? 0 : st.nseg) -
                     (options.fit_actuation ? 0 : st.nseg) -
                     (options.fit_chamber_directions ? 0 : 3 * st.nseg);
  const double sigma2 =
      2 * cost / std::max(1, problem.NumResiduals() - n_free) * result->std_inflation;
  // Variances of each block's entries (JᵀJ)⁻¹ᵢᵢ, zero where not fitted or not computed.
  BlockStds var{Eigen::VectorXd::Zero(st.nseg), Eigen::VectorXd::Zero(st.nseg),
                Eigen::VectorXd::Zero(st.nseg), Eigen::VectorXd::Zero(3 * st.nseg)};
  if (shots) {
    result->covariance_ok = SchurCovariance(st, *shots, x, options, &var);
  } else {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::SPARSE_QR;
    co.num_threads = options.num_threads;
    ceres::Covariance covariance(co);
    std::vector<std::pair<const double*, const double*>> pairs;
    for (auto* b : free) pairs.emplace_back(b, b);
    result->covariance_ok = !free.empty() && covariance.Compute(pairs, &problem);
    auto diagonal = [&](const std::vector<double>& block, bool fitted, Eigen::VectorXd* v) {
      if (!fitted || !result->covariance_ok) return;
      const int m = static_cast<int>(block.size());
      Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(m, m);
      covariance.GetCovarianceBlock(block.data(), block.data(), cov.data());
      *v = cov.diagonal();
    };
    diagonal(x.k_log, options.fit_stiffness, &var.k_log);
    diagonal(x.d_log, options.fit_damping, &var.d_log);
    diagonal(x.a_log, options.fit_actuation, &var.a_log);
    diagonal(x.psi, options.fit_chamber_directions, &var.psi);
  }
  if (!result->covariance_ok) notes->push_back("covariance: rank deficient or failed");
  auto stds = [&](const Eigen::VectorXd& v) {
    return Eigen::VectorXd((v * sigma2).cwiseMax(0).cwiseSqrt());
  };
  const BlockStds block_stds{stds(var.k_log), stds(var.d_log), stds(var.a_log), stds(var.psi)};
  FillSegmentEstimates(x, block_stds, &result->segments);
}

}  // namespace

ArmFitResult FitArmDynamics(const ArmParams& nominal, const std::vector<TimeSeriesLog>& logs,
                            const ArmFitOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  SilenceSolverLogging();
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("ArmFitOptions: " + why);
  if (logs.empty()) throw std::invalid_argument("FitArmDynamics: no logs");
  const ArmModel model = ArmModel::FromParams(nominal, "nominal arm");
  ArmData data = model.MakeData();
  const Structure st = MakeStructure(model);
  TrackSet ts = BuildTracks(model, data, nominal, logs, options);
  ArmFitResult result;
  result.q_noise_rad = ts.q_noise;

  // x is the fitted copy: ceres::Covariance orders its columns by block address, so the std
  // devs' last digits follow which copy is allocated first.
  Blocks x = NominalBlocks(nominal);
  const Blocks x_nominal = x;
  std::vector<std::string> notes;  // the solves' reports, for the message
  const Eigen::VectorXd ee_scale = EquationErrorScale(st, ts.tracks);
  if (options.equation_error)
    FitEquationError(st, ts.tracks, ee_scale, x_nominal, options, &x, &result, &notes);
  result.equation_error_params = ToParams(nominal, st, x, options.fit_chamber_directions);

  // The last stage's problem, which the uncertainty is computed from.
  ceres::Problem problem;
  std::vector<std::unique_ptr<std::vector<double>>> states;  // window initial states
  std::vector<ShotWindow> shots;
  if (options.output_error) {
    shots = AddWindowErrors(problem, st, ts, options, x, &states, &result);
    result.residuals += ConfigureBlocks(problem, x, x_nominal, options);
    FitOutputError(problem, model, data, shots, options, &ts.tracks, &result, &notes);
    MeasureOutputError(st, shots, options, &result);
  } else {
    // Uncertainty of the equation-error estimate: the same problem, rebuilt at the solution.
    result.residuals += AddEquationErrors(problem, st, ts.tracks, ee_scale,
                                          options.fit_chamber_directions, x);
    result.residuals += ConfigureBlocks(problem, x, x_nominal, options);
  }

  if (options.progress) options.progress("uncertainty (covariance of the last stage)");
  // Without continuity the window states are independent: the Schur complement window by window.
  const bool by_window = options.output_error && !(options.continuity_weight > 0);
  EstimateUncertainty(problem, st, x, options, by_window ? &shots : nullptr, &result, &notes);
  result.angles_fitted = options.fit_chamber_directions;
  result.params = ToParams(nominal, st, x, options.fit_chamber_directions);
  for (const auto& n : notes) result.message += n + "\n";
  result.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

std::string ArmFitResult::Report() const {
  // A standard deviation is shown only where the covariance gave one.
  auto sd = [this](double v, const char* format) {
    return covariance_ok && std::isfinite(v) ? fmt::format(fmt::runtime(format), v)
                                             : std::string("n/a");
  };
  std::string s;
  s += fmt::format("{:>7} {:>26} {:>26} {:>26}\n", "segment", "k_s N*m/rad (std)",
                   "d_s N*m*s/rad (std)", "a_s N*m/Pa (std)");
  for (size_t i = 0; i < segments.size(); ++i) {
    const auto& e = segments[i];
    s += fmt::format("{:>7} {:>13.5g} ({:>9}) {:>13.5g} ({:>9}) {:>13.5g} ({:>9})\n", i,
                     e.stiffness, sd(e.stiffness_std, "{:.3g}"), e.damping,
                     sd(e.damping_std, "{:.3g}"), e.gain, sd(e.gain_std, "{:.3g}"));
  }
  if (angles_fitted) {
    // Chamber j's direction within 180 deg of the default layout's 120·j (the lab's real chambers
    // 1 and 2 then read ~230 and ~115: the mirror of 120 and 240), and the spacing to the next
    // chamber (about 120 for a symmetric section).
    const double deg = 180 / std::numbers::pi;
    auto wrap_about = [](double a, double centre) {
      return a - 360 * std::ceil((a - centre - 180) / 360);
    };
    auto wrap = [&](double a) { return wrap_about(a, 0); };
    for (size_t i = 0; i < segments.size(); ++i) {
      const auto& e = segments[i];
      std::string row;
      for (int j = 0; j < 3; ++j)
        row += fmt::format("{}{:.2f} ({})", j ? ", " : "", wrap_about(e.angles_rad[j] * deg, 120 * j),
                           sd(e.angles_std_rad[j] * deg, "{:.2f}"));
      std::string spacing;
      for (int j = 0; j < 3; ++j) {
        const double gap = wrap((e.angles_rad[(j + 1) % 3] - e.angles_rad[j]) * deg);
        spacing += fmt::format("{}{:.1f}", j ? ", " : "", std::abs(gap));
      }
      s += fmt::format("segment {} chamber angles deg: {}; spacing {}\n", i, row, spacing);
    }
  }
  s += fmt::format("windows {}, residuals {}, q noise (smoothing) {:.3g} rad, output-error RMS "
                   "{:.4g} rad, std devs inflated x{:.2f} for residual correlation, {:.2f} s{}\n",
                   windows, residuals, q_noise_rad, output_error_rms, std::sqrt(std_inflation),
                   seconds,
                   converged ? "" : (usable ? ", iteration limit reached" : ", FAILED"));
  s += message;
  return s;
}

}  // namespace softmpc
