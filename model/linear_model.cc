#include "model/linear_model.h"

#include "model/dynamics.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace softmpc {

bool LinearModelOptions::IsValid(std::string* why) const {
  if (pressure_states && !(pressure_tau_s > 0)) {
    if (why) *why = "pressure_tau_s must be > 0 with pressure states";
    return false;
  }
  if (linearize_gravity && !(gravity_fd_step_rad > 0)) {
    if (why) *why = "gravity_fd_step_rad must be > 0 with linearize_gravity";
    return false;
  }
  return true;
}

LinearModelWorkspace::LinearModelWorkspace(const ArmModel& model, const LinearModelOptions& options)
    : options_(options), nq_(model.nq()), nu_(model.nu()), fd_data_(model.MakeData()) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("LinearModelOptions: " + why);
  nx_ = 2 * nq_ + (options.pressure_states ? nu_ : 0);
  nd_ = options.disturbance_input ? nq_ : 0;
  lu_B_ = Eigen::PartialPivLU<Eigen::MatrixXd>(nq_);
  Binv_K_.setZero(nq_, nq_);
  Binv_.setZero(nq_, nq_);
  identity_.setIdentity(nq_, nq_);
  Binv_D_.setZero(nq_, nq_);
  Binv_A_.setZero(nq_, nu_);
  Binv_cg_.setZero(nq_);
  cg_.setZero(nq_);
  M_.setZero(nx_, nx_ + nu_ + nd_ + 1);  // [Ac Bc Ec wc] ts: the augmented matrix's top rows
  E_.setZero(nx_, nu_ + nd_ + 1);         // [Bd Ed wd]
  dg_dq_.setZero(nq_, nq_);
  Binv_dg_.setZero(nq_, nq_);
  q_fd_.setZero(nq_);
  g_plus_.setZero(nq_);
  if (options.residual) {
    const ResidualModel& r = *options.residual;
    if (r.nq() != nq_ || r.nu() != nu_)
      throw std::invalid_argument(fmt::format(
          "LinearModelOptions: the residual is for nq = {}, nu = {}; the arm has nq = {}, nu = {}",
          r.nq(), r.nu(), nq_, nu_));
    res_ws_ = r.MakeWorkspace();
    r_.setZero(nq_);
    Binv_r_.setZero(nq_);
    dr_dq_.setZero(nq_, nq_);
    dr_ddq_.setZero(nq_, nq_);
    dr_du_.setZero(nq_, nu_);
    Binv_dr_.setZero(nq_, std::max(nq_, nu_));
  }
}

void LinearModelWorkspace::Allocate(LinearModel* out) const {
  out->Ac.setZero(nx_, nx_);
  out->Bc.setZero(nx_, nu_);
  out->wc.setZero(nx_);
  out->Ad.setZero(nx_, nx_);
  out->Bd.setZero(nx_, nu_);
  out->wd.setZero(nx_);
  out->Ec.setZero(nx_, nd_);
  out->Ed.setZero(nx_, nd_);
}

void Linearize(const ArmModel& model, const ArmData& data, LinearModelWorkspace& ws,
               LinearModel* out) {
  Linearize(model, data, Eigen::VectorXd::Zero(ws.options().residual ? model.nu() : 0), ws, out);
}

void Linearize(const ArmModel& model, const ArmData& data,
               const Eigen::Ref<const Eigen::VectorXd>& u0, LinearModelWorkspace& ws,
               LinearModel* out) {
  const int nq = ws.nq_, nu = ws.nu_, nx = ws.nx_;
  if (out->Ac.rows() != nx || out->Bc.cols() != nu || out->Ec.cols() != ws.nd_) ws.Allocate(out);
  ws.lu_B_.compute(data.B);
  ws.Binv_K_ = ws.lu_B_.solve(model.K());
  ws.Binv_D_ = ws.lu_B_.solve(model.D());
  ws.Binv_A_ = ws.lu_B_.solve(model.A());
  ws.cg_ = data.c + data.g;
  ws.Binv_cg_ = ws.lu_B_.solve(ws.cg_);

  out->Ac.setZero();
  out->Bc.setZero();
  out->wc.setZero();
  out->Ac.block(0, nq, nq, nq).setIdentity();
  out->Ac.block(nq, 0, nq, nq) = -ws.Binv_K_;
  out->Ac.block(nq, nq, nq, nq) = -ws.Binv_D_;
  out->wc.segment(nq, nq) = -ws.Binv_cg_;
  if (ws.options_.pressure_states) {
    const double inv_tau = 1.0 / ws.options_.pressure_tau_s;
    out->Ac.block(nq, 2 * nq, nq, nu) = ws.Binv_A_;
    out->Ac.block(2 * nq, 2 * nq, nu, nu).diagonal().setConstant(-inv_tau);
    out->Bc.block(2 * nq, 0, nu, nu).diagonal().setConstant(inv_tau);
  } else {
    out->Bc.block(nq, 0, nq, nu) = ws.Binv_A_;
  }
  if (ws.options_.linearize_gravity) {
    // ∂g/∂q at the linearisation state by central differences (fd_data_ keeps data intact).
    const double h = ws.options_.gravity_fd_step_rad;
    for (int j = 0; j < nq; ++j) {
      ws.q_fd_ = data.q;
      ws.q_fd_[j] += h;
      GravityTorque(model, ws.fd_data_, ws.q_fd_);
      ws.g_plus_ = ws.fd_data_.g;
      ws.q_fd_[j] -= 2 * h;
      GravityTorque(model, ws.fd_data_, ws.q_fd_);
      ws.dg_dq_.col(j) = (ws.g_plus_ - ws.fd_data_.g) / (2 * h);
    }
    ws.Binv_dg_ = ws.lu_B_.solve(ws.dg_dq_);
    out->Ac.block(nq, 0, nq, nq) -= ws.Binv_dg_;
    out->wc.segment(nq, nq).noalias() += ws.Binv_dg_ * data.q;
  }
  if (!ws.options_.affine_term) out->wc.setZero();
  if (ws.options_.residual) {
    if (u0.size() != nu)
      throw std::invalid_argument(fmt::format("Linearize: u0 has {} entries, nu = {}", u0.size(), nu));
    ws.options_.residual->Evaluate(data.q, data.dq, u0, ws.res_ws_, ws.r_, &ws.dr_dq_,
                                   &ws.dr_ddq_, &ws.dr_du_);
    // r(x) ≈ r₀ + J (x − x₀): its constant part r₀ − J x₀ into w, J into the q̈ rows.
    ws.r_.noalias() -= ws.dr_dq_ * data.q;
    ws.r_.noalias() -= ws.dr_ddq_ * data.dq;
    ws.r_.noalias() -= ws.dr_du_ * u0;
    ws.Binv_r_ = ws.lu_B_.solve(ws.r_);
    out->wc.segment(nq, nq) += ws.Binv_r_;
    auto Binv_dr = ws.Binv_dr_.leftCols(nq);
    Binv_dr = ws.lu_B_.solve(ws.dr_dq_);
    out->Ac.block(nq, 0, nq, nq) += Binv_dr;
    Binv_dr = ws.lu_B_.solve(ws.dr_ddq_);
    out->Ac.block(nq, nq, nq, nq) += Binv_dr;
    auto Binv_du = ws.Binv_dr_.leftCols(nu);
    Binv_du = ws.lu_B_.solve(ws.dr_du_);
    if (ws.options_.pressure_states)
      out->Ac.block(nq, 2 * nq, nq, nu) += Binv_du;
    else
      out->Bc.block(nq, 0, nq, nu) += Binv_du;
  }
  if (ws.nd_ > 0) {
    ws.Binv_.noalias() = ws.lu_B_.solve(ws.identity_);  // inverse() allocates a temporary
    out->Ec.setZero();
    out->Ec.block(nq, 0, nq, nq) = ws.Binv_;
  }
}

void DiscretizeLinearized(const LinearModel& continuous, double ts, LinearModelWorkspace& ws,
                          LinearModel* out) {
  if (!(ts > 0)) throw std::invalid_argument("Discretize: sample time must be > 0");
  const int nx = ws.nx_, nu = ws.nu_, nd = ws.nd_;
  if (out->Ac.rows() != nx || out->Bc.cols() != nu || out->Ec.cols() != nd) ws.Allocate(out);
  if (out != &continuous) {
    out->Ac = continuous.Ac;
    out->Bc = continuous.Bc;
    out->wc = continuous.wc;
    out->Ec = continuous.Ec;
  }
  // exp([Ac Bc Ec wc; 0 0 0 0] ts) = [Ad Bd Ed wd; 0 I], by the block form.
  ws.M_.leftCols(nx) = out->Ac * ts;
  ws.M_.middleCols(nx, nu) = out->Bc * ts;
  if (nd > 0) ws.M_.middleCols(nx + nu, nd) = out->Ec * ts;
  ws.M_.col(nx + nu + nd) = out->wc * ts;
  ws.exp_.ComputeAugmented(ws.M_.leftCols(nx), ws.M_.rightCols(nu + nd + 1), &out->Ad, &ws.E_);
  out->ts = ts;
  out->Bd = ws.E_.leftCols(nu);
  if (nd > 0) out->Ed = ws.E_.middleCols(nu, nd);
  out->wd = ws.E_.col(nu + nd);
}

void Discretize(const ArmModel& model, const ArmData& data, double ts, LinearModelWorkspace& ws,
                LinearModel* out) {
  if (!(ts > 0)) throw std::invalid_argument("Discretize: sample time must be > 0");
  Linearize(model, data, ws, out);
  DiscretizeLinearized(*out, ts, ws, out);
}

void Discretize(const ArmModel& model, const ArmData& data,
                const Eigen::Ref<const Eigen::VectorXd>& u0, double ts, LinearModelWorkspace& ws,
                LinearModel* out) {
  if (!(ts > 0)) throw std::invalid_argument("Discretize: sample time must be > 0");
  Linearize(model, data, u0, ws, out);
  DiscretizeLinearized(*out, ts, ws, out);
}

void MatrixExponentialWorkspace::Compute(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                         Eigen::MatrixXd* out) {
  // exp(A) is the block form with no G: the same products in the same order.
  ComputeAugmented(A, A.leftCols(0), out, &no_columns_);
}

void MatrixExponentialWorkspace::ComputeAugmented(const Eigen::Ref<const Eigen::MatrixXd>& F,
                                                  const Eigen::Ref<const Eigen::MatrixXd>& G,
                                                  Eigen::MatrixXd* E, Eigen::MatrixXd* H) {
  const Eigen::Index n = F.rows(), p = G.cols();
  if (F.cols() != n || G.rows() != n)
    throw std::invalid_argument("MatrixExponential: F must be square and G have F's rows");
  if (F1_.rows() != n || G1_.cols() != p) {
    for (Eigen::MatrixXd* m : {&F1_, &F2_, &F4_, &F6_, &T11_, &U11_, &V11_, &W_}) m->resize(n, n);
    for (Eigen::MatrixXd* m : {&G1_, &G2_, &G4_, &G6_, &T12_, &U12_, &V12_}) m->resize(n, p);
    lu_f_ = Eigen::PartialPivLU<Eigen::MatrixXd>(n);
  }
  if (E->rows() != n || E->cols() != n) E->resize(n, n);
  if (H->rows() != n || H->cols() != p) H->resize(n, p);
  if (!F.allFinite() || !G.allFinite()) {
    E->setConstant(std::numeric_limits<double>::quiet_NaN());
    H->setConstant(std::numeric_limits<double>::quiet_NaN());
    return;
  }
  // Padé [13/13] numerator and denominator coefficients b_0..b_13 (Higham 2005, table 10.4).
  static constexpr double b[14] = {64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
                                   1187353796428800.0,  129060195264000.0,   10559470521600.0,
                                   670442572800.0,      33522128640.0,       1323241920.0,
                                   40840800.0,          960960.0,            16380.0,
                                   182.0,               1.0};
  constexpr double kTheta13 = 5.371920351148152;
  // ‖M‖₁: M's columns are F's and G's (its last p rows are zero).
  double norm = F.cwiseAbs().colwise().sum().maxCoeff();
  if (p > 0) norm = std::max(norm, G.cwiseAbs().colwise().sum().maxCoeff());
  int s = 0;
  if (norm > kTheta13) s = static_cast<int>(std::ceil(std::log2(norm / kTheta13)));
  const double scale = std::ldexp(1.0, -s);
  // Powers of A = M / 2^s: A^k = [F^k F^(k−1) G; 0 0].
  F1_ = F * scale;
  G1_ = G * scale;
  F2_.noalias() = F1_ * F1_;
  G2_.noalias() = F1_ * G1_;
  F4_.noalias() = F2_ * F2_;
  G4_.noalias() = F2_ * G2_;
  F6_.noalias() = F4_ * F2_;
  G6_.noalias() = F4_ * G2_;
  // A polynomial with constant term c is [X11 + c I, X12; 0, c I]; a product of two
  // [X11 X12; 0 x I] [Y11 Y12; 0 y I] = [X11 Y11, X11 Y12 + y X12; 0, x y I].
  // U = A [A6 (b13 A6 + b11 A4 + b9 A2) + b7 A6 + b5 A4 + b3 A2 + b1 I]
  T11_ = b[13] * F6_ + b[11] * F4_ + b[9] * F2_;
  T12_ = b[13] * G6_ + b[11] * G4_ + b[9] * G2_;
  V11_.noalias() = F6_ * T11_;
  V12_.noalias() = F6_ * T12_;
  V11_ += b[7] * F6_ + b[5] * F4_ + b[3] * F2_;
  V12_ += b[7] * G6_ + b[5] * G4_ + b[3] * G2_;
  V11_.diagonal().array() += b[1];
  U11_.noalias() = F1_ * V11_;
  U12_.noalias() = F1_ * V12_;
  U12_ += b[1] * G1_;
  // V = A6 (b12 A6 + b10 A4 + b8 A2) + b6 A6 + b4 A4 + b2 A2 + b0 I
  T11_ = b[12] * F6_ + b[10] * F4_ + b[8] * F2_;
  T12_ = b[12] * G6_ + b[10] * G4_ + b[8] * G2_;
  V11_.noalias() = F6_ * T11_;
  V12_.noalias() = F6_ * T12_;
  V11_ += b[6] * F6_ + b[4] * F4_ + b[2] * F2_;
  V12_ += b[6] * G6_ + b[4] * G4_ + b[2] * G2_;
  V11_.diagonal().array() += b[0];
  // (V − U)⁻¹ (V + U) with V − U = [W, V12 − U12; 0, b0 I], W = V11 − U11: its top blocks are
  // W⁻¹ (V11 + U11) and W⁻¹ ((V12 + U12) − (V12 − U12)) = 2 W⁻¹ U12; its bottom is I.
  W_ = V11_ - U11_;
  lu_f_.compute(W_);
  V11_ += U11_;
  *E = lu_f_.solve(V11_);
  U12_ *= 2.0;
  *H = lu_f_.solve(U12_);
  // Squaring [E H; 0 I]² = [E², E H + H; 0 I].
  for (int i = 0; i < s; ++i) {
    G1_.noalias() = *E * *H;
    *H += G1_;
    F1_.noalias() = *E * *E;
    E->swap(F1_);
  }
}

void MatrixExponential(const Eigen::Ref<const Eigen::MatrixXd>& M, Eigen::MatrixXd* out) {
  MatrixExponentialWorkspace ws;
  ws.Compute(M, out);
}

}  // namespace softmpc
