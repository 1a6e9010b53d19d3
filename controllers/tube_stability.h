// Stability of the tube's ancillary feedback u = K (x_meas − x_0) when the inputs reach the arm
// through valves the MPC's prediction model leaves out (robust_mpc): a first-order lag τ and a
// dead time δ per pseudo-pressure.
//
// The DARE gain K is designed on (A_d, B_d) without valves; with them, the deviation dynamics
// of the sampled loop are those of
//   ẋ = A_c x + B_c p_a,   τ ṗ_a = u(t − δ) − p_a,   u_k = α K x_k  (held over each period T).
// With δ = m T + r (0 ≤ r < T) the exact discretisation over one period is
//   s_{k+1} = Φ(T) s_k + Φ(T − r) Γ(r) u_{k−m−1} + Γ(T − r) u_{k−m},   s = [x; p_a],
// Φ(t) = e^{M t}, Γ(t) = ∫₀ᵗ e^{M σ} dσ N, M = [[A_c, B_c], [0, −I/τ]], N = [0; I/τ], and the
// commands u_{k−1} … u_{k−m−1} form a delay line. The loop is stable iff the spectral radius of
// that closed-loop matrix is < 1.
//
// TubeGainScale checks it for valves τ·s, δ·s for every s in `scales` (the arm file's valves
// times each factor, so a plant with slower or faster valves is covered) and returns the largest
// α ∈ [0, 1] (bisection) for which every case has spectral radius ≤ max_spectral_radius; α = 1 if
// K passes as it is, 0 if no α > 0 does.
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <string>
#include <vector>

#include "model/linear_model.h"

namespace softmpc {

struct TubeLagCheckOptions {
  bool enabled = true;
  std::vector<double> scales = {0.5, 1.0, 1.5, 2.0};  ///< multiples of the arm file's valves
  double max_spectral_radius = 0.97;                  ///< margin below 1 (per period)
  int bisection_steps = 8;                            ///< resolution of α: 2^−steps
  bool IsValid(std::string* why) const;
};

class TubeLagCheck {
 public:
  /// nx, nu: the MPC's state (q, q̇) and input sizes; tau_s, dead_time_s: the nominal valves.
  TubeLagCheck(int nx, int nu, double period_s, double tau_s, double dead_time_s,
               const TubeLagCheckOptions& options);
  /// Largest spectral radius over the scales of the loop with gain α K (Ac: nx×nx, Bc: nx×nu
  /// continuous model of the prediction, K: nu×nx). Call Prepare first for (Ac, Bc).
  double SpectralRadius(const Eigen::MatrixXd& K, double alpha);
  /// Whether every case's spectral radius with gain α K is ≤ limit: SpectralRadius(K, α) ≤
  /// limit, decided first by a certificate, ρ(Z) ≤ ‖Z^(2^j)‖₁^(1/2^j) for Z = closed / limit
  /// (up to kMaxSquarings squarings, passed when that norm is ≤ ½), and by the eigenvalues only
  /// where the certificate does not pass. Call Prepare first.
  bool Within(const Eigen::MatrixXd& K, double alpha, double limit);
  /// How many cases Within has decided by the certificate (the rest by eigenvalues).
  long certified() const { return certified_; }
  long by_eigenvalues() const { return by_eigenvalues_; }
  static constexpr int kMaxSquarings = 10;
  /// Builds the per-scale discretisations for the continuous model (Ac, Bc).
  void Prepare(const Eigen::MatrixXd& Ac, const Eigen::MatrixXd& Bc);
  /// Prepare, then the largest admissible α (see above).
  double Scale(const Eigen::MatrixXd& Ac, const Eigen::MatrixXd& Bc, const Eigen::MatrixXd& K);

 private:
  struct Case {
    int m = 0;                       ///< whole periods of dead time
    Eigen::MatrixXd Phi, G_old, G_new;  ///< s⁺ = Phi s + G_old u_{k−m−1} + G_new u_{k−m}
    Eigen::MatrixXd closed;             ///< the closed-loop matrix (its size depends on m)
    Eigen::MatrixXd power, square;      ///< Within's powers of closed / limit
    Eigen::EigenSolver<Eigen::MatrixXd> eig;
  };
  void Discretize(const Eigen::MatrixXd& Ac, const Eigen::MatrixXd& Bc, double tau, double t,
                  Eigen::MatrixXd* Phi, Eigen::MatrixXd* Gamma);
  void BuildClosedLoop(Case& c, const Eigen::MatrixXd& K, double alpha);

  int nx_, nu_;
  double period_s_, tau_s_, dead_time_s_;
  TubeLagCheckOptions options_;
  std::vector<Case> cases_;
  Eigen::MatrixXd aug_, phi_a_, gamma_a_, phi_b_, gamma_b_;
  long certified_ = 0, by_eigenvalues_ = 0;
  MatrixExponentialWorkspace exp_ws_;
};

}  // namespace softmpc
