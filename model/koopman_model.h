// A lifted linear model of the arm (Koopman operator approximated by EDMD, issue 33): the
// measured state is lifted into observables z = ψ(history), and the lifted state moves linearly,
//
//   z_{k+1} = A z_k + B u_k,      tip_k ≈ C z_k      (u_k: the pseudo-pressure command over
//                                                     [t_k, t_k + dt), dt the model's period)
//
// The dictionary ψ, in this order (KoopmanDictionary; every block optional but q):
//   [1]                          constant (carries gravity's and the valves' offsets)
//   q_k                          measured curvature (rad, nq)
//   ũ_k                          measured chamber pressures as pseudo-pressures C p (Pa, nu)
//   q_{k−1} … q_{k−d}            delays of q (d = delays)
//   u_{k−1} … u_{k−d}            the commands applied over the last d periods
//   φ(s)                         features of s = (q_k − q_offset) / q_scale: polynomial
//                                (monomials of degree 2..degree) or Gaussian RBFs
//                                exp(−‖s − c_i‖² / (2 width²)) at centres c_i
// q is the block that predictions and the MPC read back (rows q_index() of z). The constant's and
// the delays' rows of A, B are exact shifts (identification/koopman_fit.h fits the others).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace softmpc {

struct KoopmanDictionary {
  int nq = 0, nu = 0;
  bool constant = true;
  bool pressures = true;
  int delays = 1;
  std::string features = "none";  ///< none | polynomial | rbf
  int degree = 2;                 ///< polynomial: highest total degree (2..4)
  std::vector<std::vector<int>> monomials;  ///< polynomial: indices into s, each of size ≥ 2
  Eigen::MatrixXd centres;        ///< rbf: nf × nq (scaled q)
  double rbf_width = 1.0;         ///< rbf: width in scaled q
  Eigen::VectorXd q_offset, q_scale;  ///< feature scaling (nq); empty: 0 and 1

  int num_features() const;
  int size() const;  ///< nz
  int q_index() const { return constant ? 1 : 0; }
  int pressure_index() const { return q_index() + nq; }           ///< valid if pressures
  int delay_q_index(int j) const;  ///< q_{k−1−j}, j < delays
  int delay_u_index(int j) const;  ///< u_{k−1−j}, j < delays
  int feature_index() const;
  /// z from q_k, the measured pseudo-pressures ũ_k (ignored without pressures), past_q
  /// (nq × ≥ delays, column j = q_{k−1−j}) and past_u (nu × ≥ delays, column j = u_{k−1−j}).
  /// Allocation-free when z has size().
  void Lift(const Eigen::Ref<const Eigen::VectorXd>& q,
            const Eigen::Ref<const Eigen::VectorXd>& pressures,
            const Eigen::Ref<const Eigen::MatrixXd>& past_q,
            const Eigen::Ref<const Eigen::MatrixXd>& past_u, Eigen::Ref<Eigen::VectorXd> z) const;
  bool IsValid(std::string* why) const;
};

struct KoopmanModel {
  KoopmanDictionary dictionary;
  double dt_s = 0;
  Eigen::MatrixXd A, B, C;  ///< nz × nz, nz × nu, 3 × nz (tip in m)
  /// A free-form YAML mapping: the files, options and seeds of the fit (what produced it).
  std::string provenance_yaml;
  int nz() const { return dictionary.size(); }
  bool IsValid(std::string* why) const;
};

/// Reads a `koopman:` YAML (written by SaveKoopmanModel); throws ConfigError naming the file and
/// the key.
KoopmanModel LoadKoopmanModel(const std::string& file);
/// Writes every number at full precision (a round trip is exact); throws std::runtime_error.
void SaveKoopmanModel(const KoopmanModel& model, const std::string& file);

}  // namespace softmpc
