#include "model/statics.h"

#include <Eigen/LU>
#include <Eigen/QR>
#include <string>

#include "model/dynamics.h"

namespace softmpc {

bool StaticSolveOptions::IsValid(std::string* why) const {
  if (max_iterations < 1) {
    if (why) *why = "max_iterations must be >= 1";
    return false;
  }
  if (!(tolerance > 0) || !(fd_step > 0)) {
    if (why) *why = "tolerance and fd_step must be > 0";
    return false;
  }
  return true;
}

StaticSolveResult SolveStaticEquilibrium(const ArmModel& model, ArmData& data,
                                         const Eigen::Ref<const Eigen::VectorXd>& u,
                                         Eigen::Ref<Eigen::VectorXd> q,
                                         const StaticSolveOptions& options,
                                         const Eigen::Ref<const Eigen::VectorXd>& tau_ext) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("StaticSolveOptions: " + why);
  const int nq = model.nq();
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(nq);
  Eigen::VectorXd target = model.A() * u;
  if (tau_ext.size() > 0) target += tau_ext;
  auto residual = [&](const Eigen::VectorXd& qq, Eigen::VectorXd* r) {
    Dynamics(model, data, qq, zero);
    *r = model.K() * qq + data.g - target;
  };
  StaticSolveResult result;
  Eigen::VectorXd qk = q, r(nq), rp(nq), rm(nq);
  Eigen::MatrixXd J(nq, nq);
  residual(qk, &r);
  for (int it = 0; it < options.max_iterations; ++it) {
    result.iterations = it;
    result.residual = r.lpNorm<Eigen::Infinity>();
    if (result.residual < options.tolerance) {
      result.converged = true;
      break;
    }
    for (int j = 0; j < nq; ++j) {
      Eigen::VectorXd qp = qk, qm = qk;
      qp(j) += options.fd_step;
      qm(j) -= options.fd_step;
      residual(qp, &rp);
      residual(qm, &rm);
      J.col(j) = (rp - rm) / (2 * options.fd_step);
    }
    const Eigen::VectorXd step = J.partialPivLu().solve(-r);
    // Backtracking on the residual norm keeps Newton safe far from the solution.
    double alpha = 1.0;
    Eigen::VectorXd trial(nq), rt(nq);
    for (int ls = 0; ls < 30; ++ls) {
      trial = qk + alpha * step;
      residual(trial, &rt);
      if (rt.norm() < r.norm() || ls == 29) break;
      alpha *= 0.5;
    }
    qk = trial;
    r = rt;
    result.iterations = it + 1;
    result.residual = r.lpNorm<Eigen::Infinity>();
    if (result.residual < options.tolerance) {
      result.converged = true;
      break;
    }
  }
  q = qk;
  Dynamics(model, data, qk, zero);
  return result;
}

StaticsWorkspace::StaticsWorkspace(const ArmModel& model)
    : a_solve(model.A().colPivHouseholderQr().solve(
          Eigen::MatrixXd::Identity(model.nq(), model.nq()))),
      zero(Eigen::VectorXd::Zero(model.nq())),
      rhs(model.nq()) {}

void StaticPseudoPressure(const ArmModel& model, ArmData& data,
                          const Eigen::Ref<const Eigen::VectorXd>& q, Eigen::Ref<Eigen::VectorXd> u,
                          StaticsWorkspace& ws) {
  Dynamics(model, data, q, ws.zero);
  ws.rhs.noalias() = model.K() * q;
  ws.rhs += data.g;
  u.noalias() = ws.a_solve * ws.rhs;
}

void StaticPseudoPressure(const ArmModel& model, ArmData& data,
                          const Eigen::Ref<const Eigen::VectorXd>& q, Eigen::Ref<Eigen::VectorXd> u) {
  StaticsWorkspace ws(model);
  StaticPseudoPressure(model, data, q, u, ws);
}

}  // namespace softmpc
