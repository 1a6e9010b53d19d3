#include "model/linear_model.h"

#include "model/dynamics.h"

#include <string>
#include <unsupported/Eigen/MatrixFunctions>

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
  M_.setZero(nx_ + nu_ + nd_ + 1, nx_ + nu_ + nd_ + 1);
  E_.setZero(nx_ + nu_ + nd_ + 1, nx_ + nu_ + nd_ + 1);
  dg_dq_.setZero(nq_, nq_);
  Binv_dg_.setZero(nq_, nq_);
  q_fd_.setZero(nq_);
  g_plus_.setZero(nq_);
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
      Dynamics(model, ws.fd_data_, ws.q_fd_, data.dq);
      ws.g_plus_ = ws.fd_data_.g;
      ws.q_fd_[j] -= 2 * h;
      Dynamics(model, ws.fd_data_, ws.q_fd_, data.dq);
      ws.dg_dq_.col(j) = (ws.g_plus_ - ws.fd_data_.g) / (2 * h);
    }
    ws.Binv_dg_ = ws.lu_B_.solve(ws.dg_dq_);
    out->Ac.block(nq, 0, nq, nq) -= ws.Binv_dg_;
    out->wc.segment(nq, nq).noalias() += ws.Binv_dg_ * data.q;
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
  ws.M_.setZero();
  ws.M_.topLeftCorner(nx, nx) = out->Ac * ts;
  ws.M_.block(0, nx, nx, nu) = out->Bc * ts;
  if (nd > 0) ws.M_.block(0, nx + nu, nx, nd) = out->Ec * ts;
  ws.M_.block(0, nx + nu + nd, nx, 1) = out->wc * ts;
  MatrixExponential(ws.M_, &ws.E_);
  out->ts = ts;
  out->Ad = ws.E_.topLeftCorner(nx, nx);
  out->Bd = ws.E_.block(0, nx, nx, nu);
  if (nd > 0) out->Ed = ws.E_.block(0, nx + nu, nx, nd);
  out->wd = ws.E_.block(0, nx + nu + nd, nx, 1);
}

void Discretize(const ArmModel& model, const ArmData& data, double ts, LinearModelWorkspace& ws,
                LinearModel* out) {
  if (!(ts > 0)) throw std::invalid_argument("Discretize: sample time must be > 0");
  Linearize(model, data, ws, out);
  DiscretizeLinearized(*out, ts, ws, out);
}

void MatrixExponential(const Eigen::Ref<const Eigen::MatrixXd>& M, Eigen::MatrixXd* out) {
  *out = M.exp();
}

}  // namespace softmpc
