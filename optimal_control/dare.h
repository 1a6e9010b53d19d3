// Discrete algebraic Riccati equation
//
//   P = Aᵀ P A − Aᵀ P B (R + Bᵀ P B)⁻¹ Bᵀ P A + Q,   K = −(R + Bᵀ P B)⁻¹ Bᵀ P A,
//
// so that u = K x is the infinite-horizon LQR feedback of x⁺ = A x + B u (cost Σ xᵀQx + uᵀRu)
// and A + B K is Schur stable when (A, B) is stabilisable and (A, Q^½) detectable.
//
// Method: the structured doubling algorithm (SDA, Chu, Fan, Lin 2005) with quadratic convergence,
// then Newton-Kleinman refinement steps (each a Stein equation solved by Smith doubling) until
// the relative residual is below tolerance. If doubling breaks down (singular I + G H, or a
// non-finite iterate), the fallback is the Riccati value iteration from P = Q.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <string>

namespace softmpc {

struct DareOptions {
  int max_doubling_iterations = 60;
  int max_refinement_steps = 3;
  int max_value_iterations = 20000;    ///< fallback only
  double tolerance = 1e-12;            ///< relative residual target ‖res‖_F / max(1, ‖P‖_F)
  bool IsValid(std::string* why) const;
};

enum class DareStatus { kConverged, kFallbackConverged, kNotConverged, kInvalidInput };
const char* ToString(DareStatus status);

struct DareResult {
  DareStatus status = DareStatus::kInvalidInput;
  int iterations = 0;
  double relative_residual = 0;
  bool ok() const {
    return status == DareStatus::kConverged || status == DareStatus::kFallbackConverged;
  }
};

/// Residual ‖AᵀPA − AᵀPB(R+BᵀPB)⁻¹BᵀPA + Q − P‖_F / max(1, ‖P‖_F).
double DareRelativeResidual(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                            const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                            const Eigen::MatrixXd& P);

/// Solver with preallocated buffers for one (n, m); Solve() allocates nothing on reuse with the
/// same sizes.
class DareSolver {
 public:
  explicit DareSolver(DareOptions options = {}) : options_(options) {}
  /// Solves for P (n×n) and K (m×n). Q symmetric PSD, R symmetric PD.
  DareResult Solve(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                   const Eigen::MatrixXd& R, Eigen::MatrixXd* P, Eigen::MatrixXd* K);
  const DareOptions& options() const { return options_; }

 private:
  void Resize(int n, int m);
  bool Doubling(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                const Eigen::MatrixXd& R, Eigen::MatrixXd* P, int* iterations);
  void Gain(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& R,
            const Eigen::MatrixXd& P, Eigen::MatrixXd* K);
  bool NewtonStep(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                  const Eigen::MatrixXd& R, Eigen::MatrixXd* P, Eigen::MatrixXd* K);
  bool ValueIteration(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                      const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R, Eigen::MatrixXd* P,
                      int* iterations);
  /// DareRelativeResidual without allocating.
  double Residual(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                  const Eigen::MatrixXd& R, const Eigen::MatrixXd& P);
  /// M = (M + Mᵀ)/2 in place (n×n, through tmp_).
  void Symmetrize(Eigen::MatrixXd* M);

  DareOptions options_;
  int n_ = -1, m_ = -1;
  Eigen::MatrixXd Ak_, Gk_, Hk_, W_, WA_, WG_, tmp_, tmp2_, Rinv_Bt_, S_, BtP_, BtPA_, SinvBtPA_,
      KtR_, res_, Ac_, Qc_, X_, Y_;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu_n_, lu_m_;
};

}  // namespace softmpc
