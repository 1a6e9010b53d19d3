#include "identification/koopman_fit.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

#include "common/strict_reader.h"
#include "identification/simulation.h"
#include "model/actuation.h"
#include "model/arm_data.h"
#include "model/kinematics.h"
#include "model/residual_model.h"

namespace softmpc {

bool KoopmanFitOptions::IsValid(std::string* why) const {
  if (!(dt_s > 0)) return *why = "dt_s must be > 0", false;
  if (delays < 0 || delays > 50) return *why = "delays must be in [0, 50]", false;
  if (features != "none" && features != "polynomial" && features != "rbf")
    return *why = "features must be none, polynomial or rbf", false;
  if (degree < 2 || degree > 4) return *why = "degree must be in [2, 4]", false;
  if (rbf_centres < 1 || rbf_centres > 10000) return *why = "rbf_centres must be in [1, 10000]", false;
  if (!(rbf_width > 0)) return *why = "rbf_width must be > 0", false;
  if (!(ridge >= 0)) return *why = "ridge must be >= 0", false;
  if (!(max_gap_s >= 0)) return *why = "max_gap_s must be >= 0", false;
  return true;
}

namespace {

// The keys that shape the model (a selection's candidates may set these).
void ReadShapeKeys(StrictReader& r, KoopmanFitOptions* o) {
  r.Read("constant", &o->constant);
  r.Read("pressures", &o->pressures);
  r.Read("delays", &o->delays, 0, 50);
  r.ReadChoice("features", {"none", "polynomial", "rbf"}, &o->features);
  r.Read("degree", &o->degree, 2, 4);
  r.Read("rbf_centres", &o->rbf_centres, 1, 10000);
  r.Read("rbf_width", &o->rbf_width, Positive(1e6));
  r.Read("seed", &o->seed);
  r.Read("ridge", &o->ridge, NonNegative(1e12));
}

}  // namespace

void LoadKoopmanFitOptions(const YAML::Node& node, const std::string& source,
                           KoopmanFitOptions* o, KoopmanSelectionOptions* selection) {
  StrictReader top(node, source);
  StrictReader r = top.Child("koopman_fit");
  r.Read("dt_s", &o->dt_s, Positive(10.0));
  ReadShapeKeys(r, o);
  r.Read("max_gap_s", &o->max_gap_s, NonNegative(100.0));
  r.Finish();
  std::string why;
  if (!o->IsValid(&why)) ThrowInvalid(source, "koopman_fit." + why);
  KoopmanSelectionOptions sel;
  StrictReader c = top.Child("selection");
  c.ReadChoice("method", {"none", "cv"}, &sel.method);
  c.Read("horizon_s", &sel.horizon_s, Positive(100.0));
  c.Read("stride_s", &sel.stride_s, Positive(100.0));
  const std::size_t n = c.ListSize("candidates", "a list of candidate option mappings");
  for (std::size_t i = 0; i < n; ++i) {
    StrictReader e = c.Entry("candidates", i);
    KoopmanCandidate cand{"", *o};
    ReadShapeKeys(e, &cand.options);
    e.Finish();
    if (!cand.options.IsValid(&why)) e.Invalid(why);
    cand.label = DescribeKoopmanOptions(cand.options);
    sel.candidates.push_back(cand);
  }
  c.Finish();
  top.Finish();
  if (!sel.IsValid(&why)) ThrowInvalid(source, "selection." + why);
  if (selection) *selection = sel;
}

bool KoopmanSelectionOptions::IsValid(std::string* why) const {
  if (method != "none" && method != "cv") return *why = "method must be none or cv", false;
  if (!(horizon_s > 0)) return *why = "horizon_s must be > 0", false;
  if (!(stride_s > 0)) return *why = "stride_s must be > 0", false;
  if (method == "cv" && candidates.empty())
    return *why = "candidates must not be empty with method cv", false;
  for (const auto& c : candidates)
    if (!c.options.IsValid(why)) return *why = "candidates." + *why, false;
  return true;
}

std::string DescribeKoopmanOptions(const KoopmanFitOptions& o) {
  std::string f = o.features == "rbf"          ? fmt::format("rbf {} width {:g} seed {}",
                                                             o.rbf_centres, o.rbf_width, o.seed)
                  : o.features == "polynomial" ? fmt::format("polynomial degree {}", o.degree)
                                               : std::string("no features");
  return fmt::format("{}, {} delays, pressures {}, constant {}, ridge {:g}", f, o.delays,
                     o.pressures, o.constant, o.ridge);
}

KoopmanSelection SelectKoopmanOptions(const ArmModel& arm, const std::vector<TimeSeriesLog>& logs,
                                      const KoopmanSelectionOptions& selection,
                                      const std::function<void(const std::string&)>& progress) {
  std::string why;
  if (!selection.IsValid(&why)) throw std::invalid_argument("KoopmanSelectionOptions: " + why);
  if (logs.size() < 2)
    throw std::invalid_argument(fmt::format(
        "SelectKoopmanOptions: leave-one-log-out needs at least 2 logs, got {}", logs.size()));
  if (selection.candidates.empty()) throw std::invalid_argument("SelectKoopmanOptions: no candidate");
  KoopmanSelection out;
  for (const auto& log : logs) out.logs.push_back(log.source);
  const int L = static_cast<int>(logs.size());
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t c = 0; c < selection.candidates.size(); ++c) {
    const KoopmanFitOptions& o = selection.candidates[c].options;
    KoopmanCandidateScore score;
    score.label = selection.candidates[c].label;
    double ss = 0;
    long samples = 0;
    for (int i = 0; i < L && score.failure.empty(); ++i) {
      std::vector<TimeSeriesLog> fit;
      for (int j = 0; j < L; ++j)
        if (j != i) fit.push_back(logs[j]);
      try {
        const KoopmanModel m = FitKoopmanToLogs(arm, fit, o);
        const KoopmanPredictionError e = KoopmanMultiStepError(
            arm, m, {logs[i]}, selection.horizon_s, selection.stride_s, o.max_gap_s);
        if (!std::isfinite(e.rmse_rad))
          score.failure = fmt::format("fold {} (without {}): prediction not finite", i,
                                      logs[i].source);
        ss += e.rmse_rad * e.rmse_rad * e.samples;
        samples += e.samples;
        score.windows += e.windows;
      } catch (const std::invalid_argument& e) {
        score.failure = fmt::format("fold {} (without {}): {}", i, logs[i].source, e.what());
      }
    }
    score.rmse_rad = samples ? std::sqrt(ss / samples) : NAN;
    score.eligible = score.failure.empty() && samples > 0 && std::isfinite(score.rmse_rad);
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

std::vector<KoopmanTrack> ResampleLog(const ArmModel& arm, const TimeSeriesLog& log, double dt_s,
                                      double max_gap_s) {
  if (!log.has_q()) throw std::invalid_argument(log.source + ": a Koopman fit needs logged q");
  if (!log.has_p_cmd())
    throw std::invalid_argument(log.source + ": a Koopman fit needs the commanded pressures");
  if (log.q.cols() != arm.nq())
    throw std::invalid_argument(fmt::format("{}: {} q columns, the arm has nq = {}", log.source,
                                            log.q.cols(), arm.nq()));
  const Eigen::MatrixXd p = ActualChamberPressures(log, arm.params());
  const int nq = arm.nq(), nu = arm.nu();
  std::vector<KoopmanTrack> out;
  Eigen::VectorXd a(nu), b(nu);
  for (auto [b0, e0] : log.ContiguousPieces(max_gap_s)) {
    if (e0 - b0 < 2) continue;
    const double t0 = log.time[b0], t1 = log.time[e0 - 1];
    const int n = static_cast<int>(std::floor((t1 - t0) / dt_s + 1e-9)) + 1;
    if (n < 2) continue;
    KoopmanTrack t;
    t.time.resize(n);
    t.q.resize(n, nq);
    t.pressure.resize(n, nu);
    t.command.resize(n, nu);
    int i = b0;  // time[i] <= t < time[i + 1]
    for (int j = 0; j < n; ++j) {
      const double tj = t0 + j * dt_s;
      while (i + 1 < e0 - 1 && log.time[i + 1] <= tj + 1e-12) ++i;
      const double w = std::clamp((tj - log.time[i]) / (log.time[i + 1] - log.time[i]), 0.0, 1.0);
      t.time[j] = tj;
      t.q.row(j) = (1 - w) * log.q.row(i) + w * log.q.row(i + 1);
      ChamberToPseudo(arm, p.row(i).transpose(), a);
      ChamberToPseudo(arm, p.row(i + 1).transpose(), b);
      t.pressure.row(j) = ((1 - w) * a + w * b).transpose();
      const int held = w >= 1.0 ? i + 1 : i;  // the command in force at tj
      ChamberToPseudo(arm, log.p_cmd.row(held).transpose(), a);
      t.command.row(j) = a.transpose();
    }
    out.push_back(std::move(t));
  }
  return out;
}

KoopmanDictionary MakeKoopmanDictionary(int nq, int nu, const KoopmanFitOptions& options,
                                        const Eigen::MatrixXd& q_samples) {
  KoopmanDictionary d;
  d.nq = nq;
  d.nu = nu;
  d.constant = options.constant;
  d.pressures = options.pressures;
  d.delays = options.delays;
  d.features = options.features;
  d.degree = options.degree;
  if (d.features == "none") return d;
  if (q_samples.rows() < 2 || q_samples.cols() != nq)
    throw std::invalid_argument("MakeKoopmanDictionary: too few q samples for the feature scaling");
  d.q_offset = q_samples.colwise().mean().transpose();
  d.q_scale.resize(nq);
  for (int i = 0; i < nq; ++i)
    d.q_scale[i] =
        std::max(std::sqrt((q_samples.col(i).array() - d.q_offset[i]).square().mean()), 1e-9);
  if (d.features == "polynomial") {
    for (const auto& m : AllMonomials(nq, options.degree))
      if (m.size() >= 2) d.monomials.push_back(m);
  } else {
    d.rbf_width = options.rbf_width;
    std::mt19937_64 rng(options.seed);
    std::uniform_int_distribution<Eigen::Index> pick(0, q_samples.rows() - 1);
    d.centres.resize(options.rbf_centres, nq);
    for (int k = 0; k < options.rbf_centres; ++k) {
      const Eigen::Index s = pick(rng);
      d.centres.row(k) =
          ((q_samples.row(s).transpose() - d.q_offset).cwiseQuotient(d.q_scale)).transpose();
    }
  }
  return d;
}

KoopmanSnapshots MakeSnapshots(const ArmModel& arm, const KoopmanDictionary& d,
                               const std::vector<KoopmanTrack>& tracks) {
  const int nz = d.size(), nq = d.nq, nu = d.nu, m = std::max(d.delays, 1);
  int count = 0;
  for (const auto& t : tracks) count += std::max(0, static_cast<int>(t.time.size()) - 1 - d.delays);
  KoopmanSnapshots s;
  s.Z.resize(nz, count);
  s.Zn.resize(nz, count);
  s.U.resize(nu, count);
  s.tip.resize(3, count);
  ArmData data = arm.MakeData();
  Eigen::MatrixXd pq(nq, m), pu(nu, m);
  int c = 0;
  auto lift = [&](const KoopmanTrack& t, int k, Eigen::Ref<Eigen::VectorXd> z) {
    for (int j = 0; j < d.delays; ++j) {
      pq.col(j) = t.q.row(k - 1 - j).transpose();
      pu.col(j) = t.command.row(k - 1 - j).transpose();
    }
    d.Lift(t.q.row(k).transpose(), t.pressure.row(k).transpose(), pq, pu, z);
  };
  for (const auto& t : tracks) {
    const int n = static_cast<int>(t.time.size());
    for (int k = d.delays; k + 1 < n; ++k, ++c) {
      lift(t, k, s.Z.col(c));
      lift(t, k + 1, s.Zn.col(c));
      s.U.col(c) = t.command.row(k).transpose();
      Kinematics(arm, data, t.q.row(k).transpose());
      s.tip.col(c) = data.tip;
    }
  }
  return s;
}

namespace {

// argmin_Θ ‖Y − Θ X‖² + λ N ‖Θ S‖² (S = diag of the rows' std of X; the rows not `penalised`
// scaled by their largest magnitude and not penalised), as the least squares of the stacked
// system [Xsᵀ; √(λN) P] Θsᵀ = [Yᵀ; 0] by a complete orthogonal decomposition (rank-revealing:
// collinear regressors get the minimum-norm weights instead of failing).
Eigen::MatrixXd RidgeRows(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y, double ridge,
                          const std::vector<bool>& penalised) {
  const Eigen::Index n = X.rows(), N = X.cols();
  Eigen::VectorXd scale(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double mean = X.row(i).mean();
    const double sd = std::sqrt((X.row(i).array() - mean).square().mean());
    scale[i] = penalised[i] && sd > 0 ? sd : std::max(1.0, X.row(i).cwiseAbs().maxCoeff());
  }
  Eigen::Index extra = 0;
  for (Eigen::Index i = 0; i < n; ++i) extra += ridge > 0 && penalised[i];
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(N + extra, n), R = Eigen::MatrixXd::Zero(N + extra, Y.rows());
  M.topRows(N) = X.transpose() * scale.cwiseInverse().asDiagonal();
  R.topRows(N) = Y.transpose();
  for (Eigen::Index i = 0, e = N; i < n; ++i)
    if (ridge > 0 && penalised[i]) M(e++, i) = std::sqrt(ridge * static_cast<double>(N));
  const Eigen::MatrixXd Ts = Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>(M).solve(R);
  const Eigen::MatrixXd T = (scale.cwiseInverse().asDiagonal() * Ts).transpose();
  if (!T.allFinite()) throw std::invalid_argument("FitKoopman: non-finite fit (raise ridge)");
  return T;
}

}  // namespace

KoopmanModel FitKoopman(const KoopmanDictionary& d, const KoopmanSnapshots& s, double ridge,
                        double dt_s) {
  std::string why;
  if (!d.IsValid(&why)) throw std::invalid_argument("FitKoopman: dictionary: " + why);
  const int nz = d.size(), nu = d.nu, nq = d.nq, N = s.size();
  if (s.Z.rows() != nz || s.Zn.rows() != nz || s.U.rows() != nu || s.tip.rows() != 3)
    throw std::invalid_argument("FitKoopman: snapshots of another dictionary");
  if (N <= nz + nu)
    throw std::invalid_argument(fmt::format(
        "FitKoopman: {} snapshots for {} regressors (need more snapshots)", N, nz + nu));
  if (!s.Z.allFinite() || !s.Zn.allFinite() || !s.U.allFinite() || !s.tip.allFinite())
    throw std::invalid_argument("FitKoopman: a snapshot is not finite");
  KoopmanModel m;
  m.dictionary = d;
  m.dt_s = dt_s;
  m.A = Eigen::MatrixXd::Zero(nz, nz);
  m.B = Eigen::MatrixXd::Zero(nz, nu);
  // The exact rows: the constant stays 1, the delays shift.
  if (d.constant) m.A(0, 0) = 1.0;
  for (int j = 0; j < d.delays; ++j) {
    const int prev_q = j == 0 ? d.q_index() : d.delay_q_index(j - 1);
    m.A.block(d.delay_q_index(j), prev_q, nq, nq).setIdentity();
    if (j == 0)
      m.B.block(d.delay_u_index(0), 0, nu, nu).setIdentity();
    else
      m.A.block(d.delay_u_index(j), d.delay_u_index(j - 1), nu, nu).setIdentity();
  }
  // The fitted rows: q, pressures, features.
  std::vector<int> rows;
  for (int i = 0; i < nq; ++i) rows.push_back(d.q_index() + i);
  if (d.pressures)
    for (int i = 0; i < nu; ++i) rows.push_back(d.pressure_index() + i);
  for (int i = 0; i < d.num_features(); ++i) rows.push_back(d.feature_index() + i);
  Eigen::MatrixXd X(nz + nu, N), Y(rows.size(), N);
  X << s.Z, s.U;
  for (std::size_t r = 0; r < rows.size(); ++r) Y.row(r) = s.Zn.row(rows[r]);
  std::vector<bool> penalised(nz + nu, true);
  if (d.constant) penalised[0] = false;
  const Eigen::MatrixXd T = RidgeRows(X, Y, ridge, penalised);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    m.A.row(rows[r]) = T.row(r).head(nz);
    m.B.row(rows[r]) = T.row(r).tail(nu);
  }
  m.C = RidgeRows(s.Z, s.tip, ridge, std::vector<bool>(penalised.begin(), penalised.begin() + nz));
  return m;
}

KoopmanModel FitKoopmanToLogs(const ArmModel& arm, const std::vector<TimeSeriesLog>& logs,
                              const KoopmanFitOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("KoopmanFitOptions: " + why);
  std::vector<KoopmanTrack> tracks;
  int rows = 0;
  for (const auto& log : logs)
    for (auto& t : ResampleLog(arm, log, options.dt_s, options.max_gap_s)) {
      rows += static_cast<int>(t.q.rows());
      tracks.push_back(std::move(t));
    }
  Eigen::MatrixXd q(rows, arm.nq());
  int r = 0;
  for (const auto& t : tracks) {
    q.middleRows(r, t.q.rows()) = t.q;
    r += static_cast<int>(t.q.rows());
  }
  const KoopmanDictionary d = MakeKoopmanDictionary(arm.nq(), arm.nu(), options, q);
  return FitKoopman(d, MakeSnapshots(arm, d, tracks), options.ridge, options.dt_s);
}

KoopmanPredictionError KoopmanMultiStepError(const ArmModel& arm, const KoopmanModel& model,
                                             const std::vector<TimeSeriesLog>& logs,
                                             double horizon_s, double stride_s, double max_gap_s) {
  const KoopmanDictionary& d = model.dictionary;
  const int nz = d.size(), nq = d.nq, nu = d.nu, m = std::max(d.delays, 1);
  const int steps = std::max(1, static_cast<int>(std::lround(horizon_s / model.dt_s)));
  const int stride = std::max(1, static_cast<int>(std::lround(stride_s / model.dt_s)));
  KoopmanPredictionError out;
  double ss = 0;
  Eigen::VectorXd z(nz), zn(nz);
  Eigen::MatrixXd pq(nq, m), pu(nu, m);
  for (const auto& log : logs) {
    for (const auto& t : ResampleLog(arm, log, model.dt_s, max_gap_s)) {
      const int n = static_cast<int>(t.time.size());
      for (int k0 = d.delays; k0 + steps < n; k0 += stride) {
        for (int j = 0; j < d.delays; ++j) {
          pq.col(j) = t.q.row(k0 - 1 - j).transpose();
          pu.col(j) = t.command.row(k0 - 1 - j).transpose();
        }
        d.Lift(t.q.row(k0).transpose(), t.pressure.row(k0).transpose(), pq, pu, z);
        for (int j = 1; j <= steps; ++j) {
          zn.noalias() = model.A * z + model.B * t.command.row(k0 + j - 1).transpose();
          z.swap(zn);
          ss += (z.segment(d.q_index(), nq) - t.q.row(k0 + j).transpose()).squaredNorm();
          out.samples += nq;
        }
        ++out.windows;
      }
    }
  }
  out.rmse_rad = out.samples ? std::sqrt(ss / out.samples) : 0.0;
  return out;
}

}  // namespace softmpc
