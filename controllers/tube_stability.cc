#include "controllers/tube_stability.h"

#include <cmath>
#include <stdexcept>

#include "model/linear_model.h"

namespace softmpc {

bool TubeLagCheckOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* s) {
    if (why) *why = s;
    return false;
  };
  if (scales.empty()) return fail("tube.lag_check.scales must not be empty");
  for (double s : scales)
    if (!(s > 0 && s <= 100)) return fail("tube.lag_check.scales must be in (0, 100]");
  if (!(max_spectral_radius > 0 && max_spectral_radius <= 1))
    return fail("tube.lag_check.max_spectral_radius must be in (0, 1]");
  if (bisection_steps < 1 || bisection_steps > 50)
    return fail("tube.lag_check.bisection_steps must be in [1, 50]");
  return true;
}

TubeLagCheck::TubeLagCheck(int nx, int nu, double period_s, double tau_s, double dead_time_s,
                           const TubeLagCheckOptions& options)
    : nx_(nx), nu_(nu), period_s_(period_s), tau_s_(tau_s), dead_time_s_(dead_time_s),
      options_(options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument(why);
  if (!(period_s > 0) || !(tau_s > 0) || !(dead_time_s >= 0))
    throw std::invalid_argument("TubeLagCheck: period and valve lag must be > 0, dead time ≥ 0");
  cases_.resize(options.scales.size());
  const int ns = nx + nu;
  for (std::size_t i = 0; i < cases_.size(); ++i) {
    const double delay = dead_time_s * options.scales[i];
    cases_[i].m = static_cast<int>(std::floor(delay / period_s + 1e-9));
    cases_[i].Phi.setZero(ns, ns);
    cases_[i].G_old.setZero(ns, nu);
    cases_[i].G_new.setZero(ns, nu);
    const int nz = ns + (cases_[i].m + 1) * nu;
    cases_[i].closed.setZero(nz, nz);
    cases_[i].power.setZero(nz, nz);
    cases_[i].square.setZero(nz, nz);
    cases_[i].eig = Eigen::EigenSolver<Eigen::MatrixXd>(nz);
  }
}

void TubeLagCheck::Discretize(const Eigen::MatrixXd& Ac, const Eigen::MatrixXd& Bc, double tau,
                              double t, Eigen::MatrixXd* Phi, Eigen::MatrixXd* Gamma) {
  // exp([Ac Bc 0; 0 −I/τ I/τ; 0 0 0] t): its top rows [Phi Gamma] by the block form.
  const int ns = nx_ + nu_;
  aug_.setZero(ns, ns + nu_);
  aug_.topLeftCorner(nx_, nx_) = Ac * t;
  aug_.block(0, nx_, nx_, nu_) = Bc * t;
  aug_.block(nx_, nx_, nu_, nu_).diagonal().setConstant(-t / tau);
  aug_.block(nx_, ns, nu_, nu_).diagonal().setConstant(t / tau);
  exp_ws_.ComputeAugmented(aug_.leftCols(ns), aug_.rightCols(nu_), Phi, Gamma);
}

void TubeLagCheck::Prepare(const Eigen::MatrixXd& Ac, const Eigen::MatrixXd& Bc) {
  if (Ac.rows() != nx_ || Ac.cols() != nx_ || Bc.rows() != nx_ || Bc.cols() != nu_)
    throw std::invalid_argument("TubeLagCheck: wrong model size");
  const double T = period_s_;
  for (std::size_t i = 0; i < cases_.size(); ++i) {
    Case& c = cases_[i];
    const double tau = tau_s_ * options_.scales[i];
    const double r = dead_time_s_ * options_.scales[i] - c.m * T;
    if (r > 1e-12) {
      // Two pieces of the period; Φ(T) = Φ(T − r) Φ(r) (no third exponential).
      Discretize(Ac, Bc, tau, r, &phi_a_, &gamma_a_);
      Discretize(Ac, Bc, tau, T - r, &phi_b_, &gamma_b_);
      c.Phi.noalias() = phi_b_ * phi_a_;
      c.G_old.noalias() = phi_b_ * gamma_a_;
      c.G_new = gamma_b_;
    } else {
      Discretize(Ac, Bc, tau, T, &c.Phi, &gamma_a_);
      c.G_old.setZero();
      c.G_new = gamma_a_;
    }
  }
}

void TubeLagCheck::BuildClosedLoop(Case& c, const Eigen::MatrixXd& K, double alpha) {
  const int ns = nx_ + nu_, nu = nu_, m = c.m;
  Eigen::MatrixXd& closed = c.closed;
  closed.setZero();
  // s⁺ = Phi s + G_old u_{k−m−1} + G_new u_{k−m}; line block j = u_{k−1−j}.
  closed.topLeftCorner(ns, ns) = c.Phi;
  closed.block(0, ns + m * nu, ns, nu) += c.G_old;
  if (m == 0)
    closed.block(0, 0, ns, nx_).noalias() += alpha * c.G_new * K;
  else
    closed.block(0, ns + (m - 1) * nu, ns, nu) += c.G_new;
  // line⁺: block 0 = u_k = α K x, block j = block j−1.
  closed.block(ns, 0, nu, nx_) = alpha * K;
  for (int j = 1; j <= m; ++j)
    closed.block(ns + j * nu, ns + (j - 1) * nu, nu, nu).setIdentity();
}

double TubeLagCheck::SpectralRadius(const Eigen::MatrixXd& K, double alpha) {
  double worst = 0;
  for (Case& c : cases_) {
    BuildClosedLoop(c, K, alpha);
    c.eig.compute(c.closed, false);
    if (c.eig.info() != Eigen::Success) return INFINITY;
    worst = std::max(worst, c.eig.eigenvalues().cwiseAbs().maxCoeff());
  }
  return worst;
}

bool TubeLagCheck::Within(const Eigen::MatrixXd& K, double alpha, double limit) {
  for (Case& c : cases_) {
    BuildClosedLoop(c, K, alpha);
    // ρ(Z)^(2^j) = ρ(Z^(2^j)) ≤ ‖Z^(2^j)‖₁: a norm ≤ ½ proves ρ(Z) < 1 with a margin far
    // above the rounding of the products.
    c.power = c.closed / limit;
    bool certified = false;
    for (int j = 0; j <= kMaxSquarings; ++j) {
      if (j > 0) {
        c.square.noalias() = c.power * c.power;
        c.power.swap(c.square);
      }
      const double norm = c.power.cwiseAbs().colwise().sum().maxCoeff();
      if (norm <= 0.5) {
        certified = true;
        break;
      }
      if (!(norm < 1e100)) break;  // growing (or not finite): the eigenvalues decide
    }
    if (certified) {
      ++certified_;
      continue;
    }
    ++by_eigenvalues_;
    c.eig.compute(c.closed, false);
    if (c.eig.info() != Eigen::Success) return false;
    if (!(c.eig.eigenvalues().cwiseAbs().maxCoeff() <= limit)) return false;
  }
  return true;
}

double TubeLagCheck::Scale(const Eigen::MatrixXd& Ac, const Eigen::MatrixXd& Bc,
                           const Eigen::MatrixXd& K) {
  Prepare(Ac, Bc);
  const double limit = options_.max_spectral_radius;
  if (Within(K, 1.0, limit)) return 1.0;
  // The open loop itself (with valves) too slow: no feedback.
  if (!Within(K, 0.0, limit)) return 0.0;
  double lo = 0, hi = 1;
  for (int i = 0; i < options_.bisection_steps; ++i) {
    const double mid = 0.5 * (lo + hi);
    (Within(K, mid, limit) ? lo : hi) = mid;
  }
  return lo;
}

}  // namespace softmpc
