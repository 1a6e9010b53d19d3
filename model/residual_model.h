// A learned residual of the arm's equation of motion (issue 33): the generalised force the
// physics model does not explain,
//
//   B q̈ + c + g + K q + D q̇ = A u + r(q, q̇, u),
//
// as a linear-in-features model r(x) = W φ(z), x = [q; q̇; u] (u: the pseudo-pressures, Pa,
// nu = 2 per segment, what the MPC commands), z = (x − offset) ./ scale. Features:
//   polynomial: monomials of z (each a list of input indices, repeats for powers; [] is 1);
//   fourier:    √(2/M) cos(Ω z + b) (random Fourier features, M = rows of Ω).
// Value and Jacobian ∂r/∂(q, q̇, u) are exact and cost O(nq · features). The uncertainty is the
// fit's residual std per coordinate (std_nm, the std of a new equation-error sample about the
// model on the fit data); identification/residual_fit.h fits it, this file evaluates it.
// File format (YAML, written by SaveResidualModel, read back exactly):
//
//   residual:
//     nq: 4
//     nu: 4
//     features: {type: polynomial, monomials: [[], [0], [0, 1], ...]}   # or
//     features: {type: fourier, omega: [[...] × M], phase: [...M]}
//     input_offset: [... 2nq + nu]
//     input_scale: [... 2nq + nu]        # > 0
//     weights: [[... features] × nq]     # N m per feature
//     std_nm: [... nq]                   # ≥ 0
//     fit: {arm: FILE, logs: [FILE...], seeds: [...], ...}   # provenance, free-form mapping
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

namespace YAML {
class Node;
}

namespace softmpc {

struct ResidualFeatures {
  std::string type = "polynomial";       ///< polynomial | fourier
  std::vector<std::vector<int>> monomials;  ///< polynomial: input indices per monomial
  Eigen::MatrixXd omega;                 ///< fourier: M × nz frequencies
  Eigen::VectorXd phase;                 ///< fourier: M phases
  int size() const {
    return type == "fourier" ? static_cast<int>(omega.rows()) : static_cast<int>(monomials.size());
  }
};

/// The monomials of n inputs of total degree ≤ degree (degree 0 first, then in lexicographic
/// order of sorted index lists): the polynomial features of a fit.
std::vector<std::vector<int>> AllMonomials(int n, int degree);

/// The monomials of AllMonomials(q.size(), 2) at q: 1, q_0 … q_{n−1}, then q_i q_j for i ≤ j in
/// row order ((n + 1)(n + 2)/2 values; the twin's tip offset, plants/twin_plant.h).
Eigen::VectorXd QuadraticFeatures(const Eigen::Ref<const Eigen::VectorXd>& q);

/// Buffers for ResidualModel::Evaluate (no allocation once sized).
struct ResidualWorkspace {
  Eigen::VectorXd z, phi;
  Eigen::MatrixXd dphi;  ///< features × nz, ∂φ/∂z
};

class ResidualModel {
 public:
  ResidualModel() = default;
  /// Checks the sizes; throws std::invalid_argument naming the part that does not fit.
  ResidualModel(int nq, int nu, ResidualFeatures features, Eigen::VectorXd input_offset,
                Eigen::VectorXd input_scale, Eigen::MatrixXd weights, Eigen::VectorXd std_nm);
  /// A residual of zero (weights 0, the constant feature only).
  static ResidualModel Zero(int nq, int nu);

  int nq() const { return nq_; }
  int nu() const { return nu_; }
  int nz() const { return 2 * nq_ + nu_; }
  int num_features() const { return features_.size(); }
  const ResidualFeatures& features() const { return features_; }
  const Eigen::VectorXd& input_offset() const { return input_offset_; }
  const Eigen::VectorXd& input_scale() const { return input_scale_; }
  const Eigen::MatrixXd& weights() const { return weights_; }
  const Eigen::VectorXd& std_nm() const { return std_nm_; }
  /// Provenance (the fit's files, seeds and options) as written under `fit:`, a YAML mapping.
  std::string provenance_yaml;

  ResidualWorkspace MakeWorkspace() const;
  /// φ(x) into ws.phi (and ∂φ/∂z into ws.dphi if with_jacobian); x = [q; q̇; u].
  void Features(const Eigen::Ref<const Eigen::VectorXd>& x, ResidualWorkspace& ws,
                bool with_jacobian) const;
  /// r(q, q̇, u) (nq); Jacobians (nq×nq, nq×nq, nq×nu) if the pointers are not null.
  void Evaluate(const Eigen::Ref<const Eigen::VectorXd>& q,
                const Eigen::Ref<const Eigen::VectorXd>& dq,
                const Eigen::Ref<const Eigen::VectorXd>& u, ResidualWorkspace& ws,
                Eigen::Ref<Eigen::VectorXd> r, Eigen::MatrixXd* dr_dq = nullptr,
                Eigen::MatrixXd* dr_ddq = nullptr, Eigen::MatrixXd* dr_du = nullptr) const;

 private:
  int nq_ = 0, nu_ = 0;
  ResidualFeatures features_;
  Eigen::VectorXd input_offset_, input_scale_;
  Eigen::MatrixXd weights_;
  Eigen::VectorXd std_nm_;
};

/// Reads a residual file (format above). Throws ConfigError naming the file and the key.
ResidualModel LoadResidualModel(const std::filesystem::path& file);
/// Writes it so that LoadResidualModel reads back the same numbers (17 significant digits).
void SaveResidualModel(const ResidualModel& model, const std::filesystem::path& file);
/// The YAML text SaveResidualModel writes.
std::string ResidualModelYaml(const ResidualModel& model);

}  // namespace softmpc
