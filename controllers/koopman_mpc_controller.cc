#include "controllers/koopman_mpc_controller.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <stdexcept>

#include "common/strict_reader.h"
#include "model/actuation.h"

namespace softmpc {

bool KoopmanMpcOptions::IsValid(int nq, int nu, std::string* why) const {
  if (!(period_s > 0)) return *why = "period_s must be > 0", false;
  if (horizon < 1 || horizon > 100) return *why = "horizon must be in [1, 100]", false;
  if (!(weight_tip >= 0) || !(weight_tip_terminal >= 0))
    return *why = "weights.tip and weights.tip_terminal must be >= 0", false;
  if (!(weight_du >= 0) || !(weight_u >= 0) || !(weight_du + weight_u > 0))
    return *why = "weights.du and weights.u must be >= 0, not both 0", false;
  if (!(du_max_pa > 0)) return *why = "du_max_pa must be > 0", false;
  if (!model) return *why = "model.koopman must name a Koopman model file", false;
  if (!model->IsValid(why)) return false;
  if (model->dictionary.nq != nq || model->dictionary.nu != nu)
    return *why = fmt::format("model.koopman is a model for nq = {}, nu = {}; the arm has nq = {}, "
                              "nu = {}",
                              model->dictionary.nq, model->dictionary.nu, nq, nu),
           false;
  if (std::abs(model->dt_s - period_s) > 1e-9 * period_s)
    return *why = fmt::format("period_s must be the model's dt_s ({:g} s), got {:g} s",
                              model->dt_s, period_s),
           false;
  return qp.IsValid(why);
}

KoopmanMpcOptions LoadKoopmanMpcOptions(const YAML::Node& node, const std::string& source,
                                        const ArmModel& arm) {
  KoopmanMpcOptions o;
  StrictReader r(node, source);
  std::string type = "koopman_mpc";
  r.Read("type", &type);
  if (type != "koopman_mpc") r.Fail("type", "expected 'koopman_mpc', got '" + type + "'");
  r.Read("period_s", &o.period_s, Positive(10.0));
  r.Read("horizon", &o.horizon, 1, 100);
  {
    StrictReader w = r.Child("weights");
    w.Read("tip", &o.weight_tip, NonNegative(1e12));
    w.Read("tip_terminal", &o.weight_tip_terminal, NonNegative(1e12));
    w.Read("u", &o.weight_u, NonNegative(1e6));
    w.Read("du", &o.weight_du, NonNegative(1e6));
    w.Finish();
  }
  r.Read("du_max_pa", &o.du_max_pa, Positive(1e6));
  {
    StrictReader s = r.Child("solver");
    s.Read("max_iterations", &o.qp.max_iterations, 1, 1000);
    s.Read("tolerance", &o.qp.tolerance, Positive(1.0));
    s.Read("polish", &o.qp.polish);
    s.Finish();
  }
  {
    StrictReader m = r.Child("model");
    m.RequireKey("koopman");
    m.Read("koopman", &o.model_file);
    // A relative path: from the working directory, else from the directory of the file that
    // names it (config/controllers/koopman_mpc.yaml names ../koopman/...).
    namespace fs = std::filesystem;
    std::error_code ec;
    if (!fs::is_regular_file(o.model_file, ec) && fs::path(o.model_file).is_relative() &&
        fs::is_regular_file(source, ec)) {
      const fs::path beside = fs::path(source).parent_path() / o.model_file;
      if (fs::is_regular_file(beside, ec)) o.model_file = beside.lexically_normal().string();
    }
    if (!fs::is_regular_file(o.model_file, ec))
      m.Fail("koopman", fmt::format("no Koopman model file '{}' (relative paths are taken from the "
                                    "working directory, else from the directory of {})",
                                    o.model_file, source));
    o.model = std::make_shared<KoopmanModel>(LoadKoopmanModel(o.model_file));
    if (o.model->dictionary.nq != arm.nq() || o.model->dictionary.nu != arm.nu())
      m.Fail("koopman", fmt::format("'{}' is a model for nq = {}, nu = {}; the arm has nq = {}, "
                                    "nu = {}",
                                    o.model_file, o.model->dictionary.nq, o.model->dictionary.nu,
                                    arm.nq(), arm.nu()));
    m.Finish();
  }
  r.Finish();
  std::string why;
  if (!o.IsValid(arm.nq(), arm.nu(), &why)) ThrowInvalid(source, why);
  return o;
}

KoopmanMpcController::KoopmanMpcController(const ArmModel& arm, const KoopmanMpcOptions& options)
    : arm_(arm), options_(options), limiter_(arm, options.du_max_pa, 0.0), solver_(options.qp) {
  std::string why;
  if (!options.IsValid(arm.nq(), arm.nu(), &why))
    throw std::invalid_argument("KoopmanMpcOptions: " + why);
  const KoopmanModel& m = *options_.model;
  const int nz = m.nz(), nu = arm.nu(), nx = nz + nu, N = options_.horizon;
  ActuationPolytope(arm, &H_, &h_);
  const int ng = nu + static_cast<int>(H_.rows());
  std::vector<int> nxs(N + 1, nx), nus(N + 1, nu), ngs(N + 1, ng);
  nus[N] = 0;
  ngs[N] = 0;
  qp_.Resize(nxs, nus, ngs);
  // What does not change from step to step: dynamics, Hessians, constraint rows.
  const Eigen::MatrixXd CtC = m.C.transpose() * m.C;
  for (int k = 0; k <= N; ++k) {
    const double w = k == 0 ? 0.0 : (k == N ? options_.weight_tip_terminal : options_.weight_tip);
    qp_.Q[k].topLeftCorner(nz, nz) = 2 * w * CtC;
    if (k < N) {
      qp_.A[k].topLeftCorner(nz, nz) = m.A;
      qp_.B[k].topRows(nz) = m.B;
      qp_.B[k].bottomRows(nu).setIdentity();
      // du ‖u_k − u_{k−1}‖² + u ‖u_k‖² (x_k's last nu entries are u_{k−1}).
      qp_.Q[k].bottomRightCorner(nu, nu) += 2 * options_.weight_du * Eigen::MatrixXd::Identity(nu, nu);
      qp_.R[k] = 2 * (options_.weight_du + options_.weight_u) * Eigen::MatrixXd::Identity(nu, nu);
      qp_.S[k].rightCols(nu) = -2 * options_.weight_du * Eigen::MatrixXd::Identity(nu, nu);
      // Rate rows u_k − u_{k−1} ∈ ±Δu_max, then the hexagons H u_k ≤ h.
      qp_.C[k].topRightCorner(nu, nu) = -Eigen::MatrixXd::Identity(nu, nu);
      qp_.D[k].topRows(nu).setIdentity();
      qp_.g_lo[k].head(nu).setConstant(-options_.du_max_pa);
      qp_.g_hi[k].head(nu).setConstant(options_.du_max_pa);
      qp_.D[k].bottomRows(H_.rows()) = H_;
      qp_.g_hi[k].tail(H_.rows()) = h_;
    }
  }
  solver_.Setup(qp_, &solution_);
  const int d = std::max(m.dictionary.delays, 1);
  past_q_.setZero(arm.nq(), d);
  past_u_.setZero(nu, d);
  z_.setZero(nz);
  pressure_.setZero(nu);
  u_prev_.setZero(nu);
  u_cand_.setZero(nu);
  tip_err_.setZero(3);
  command_.pseudo_pressures.setZero(nu);
  command_.chamber_pressures.setZero(arm.num_chambers());
}

KoopmanMpcController::~KoopmanMpcController() = default;

void KoopmanMpcController::Reset(const Observation& first) {
  stats_ = ControllerStats();
  limiter_.FromMeasured(first.chamber_pressures, u_prev_);
  const bool q_ok = first.q.size() == arm_.nq() && first.q.allFinite();
  for (int j = 0; j < past_q_.cols(); ++j) {
    if (q_ok) past_q_.col(j) = first.q;
    else past_q_.col(j).setZero();
    past_u_.col(j) = u_prev_;
  }
  for (auto& x : solution_.x) x.setZero();
  for (auto& u : solution_.u) u.setZero();
  command_.pseudo_pressures = u_prev_;
  limiter_.ToChambers(u_prev_, command_.chamber_pressures);
}

bool KoopmanMpcController::Solve(const Observation& now, const ReferencePreview& ref) {
  const KoopmanModel& m = *options_.model;
  const int nz = m.nz(), nu = arm_.nu(), N = options_.horizon;
  stats_.status = SolveStatus::kInvalidInput;
  if (now.q.size() != arm_.nq() || !now.q.allFinite()) return false;
  if (static_cast<int>(ref.points.size()) < N + 1) return false;
  for (int k = 1; k <= N; ++k)
    if (!ref.points[k].allFinite()) return false;
  if (m.dictionary.pressures) {
    if (now.chamber_pressures.size() != arm_.num_chambers() || !now.chamber_pressures.allFinite())
      return false;
    ChamberToPseudo(arm_, now.chamber_pressures, pressure_);
  }
  m.dictionary.Lift(now.q, pressure_, past_q_, past_u_, z_);
  qp_.x_lo[0].head(nz) = z_;
  qp_.x_hi[0].head(nz) = z_;
  qp_.x_lo[0].tail(nu) = u_prev_;
  qp_.x_hi[0].tail(nu) = u_prev_;
  for (int k = 1; k <= N; ++k) {
    const double w = k == N ? options_.weight_tip_terminal : options_.weight_tip;
    qp_.q[k].head(nz).noalias() = -2 * w * (m.C.transpose() * ref.points[k]);
  }
  const QpStatus status = solver_.Solve(qp_, &solution_);
  stats_.iterations = solution_.iterations;
  stats_.status = status == QpStatus::kIterationLimit ? SolveStatus::kIterationLimit
                  : status == QpStatus::kInfeasible   ? SolveStatus::kInfeasible
                                                      : SolveStatus::kNumericalFailure;
  if (status != QpStatus::kSolved && status != QpStatus::kAcceptable) return false;
  if (!(solution_.res_inequality <= 1e-6) || !solution_.u[0].allFinite()) return false;
  u_cand_ = solution_.u[0];
  return true;
}

const Command& KoopmanMpcController::Compute(const Observation& now, const ReferencePreview& ref) {
  const auto t0 = std::chrono::steady_clock::now();
  stats_.fallback = false;
  const bool ok = Solve(now, ref);
  if (ok) {
    stats_.status = SolveStatus::kSolved;
  } else {
    u_cand_ = u_prev_;
    stats_.fallback = true;
    ++stats_.fallback_count;
  }
  stats_.saturated = limiter_.Apply(u_prev_, u_cand_);
  // The history the next lift reads: this measurement and the command applied now.
  for (int j = static_cast<int>(past_q_.cols()) - 1; j > 0; --j) {
    past_q_.col(j) = past_q_.col(j - 1);
    past_u_.col(j) = past_u_.col(j - 1);
  }
  if (now.q.size() == arm_.nq() && now.q.allFinite()) past_q_.col(0) = now.q;
  past_u_.col(0) = u_cand_;
  FinishStep(limiter_, u_cand_, u_prev_, command_, stats_, t0);
  return command_;
}

}  // namespace softmpc
