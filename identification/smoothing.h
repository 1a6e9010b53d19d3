// Smoothed signals and derivatives from sampled data, for equation-error fits and as the
// reference trajectory of the output-error fit.
#pragma once

#include <Eigen/Core>
#include <string>

namespace softmpc {

struct SmoothingOptions {
  /// Local polynomial fit over samples with |t − t_k| ≤ half_window_s (Savitzky–Golay on
  /// non-uniform time), widened to at least min_half_samples samples on each side.
  double half_window_s = 0.04;
  int min_half_samples = 3;
  int degree = 3;  ///< ≥ 2 (second derivatives are needed)
  bool IsValid(std::string* why) const;
};

struct SmoothedSignal {
  Eigen::MatrixXd value, d1, d2;  ///< N×m each: smoothed signal, first and second time derivative
};

/// Smooths every column of `signal` (N×m, rows at `time`, strictly increasing, N ≥ degree + 1).
SmoothedSignal SmoothDerivatives(const Eigen::Ref<const Eigen::VectorXd>& time,
                                 const Eigen::Ref<const Eigen::MatrixXd>& signal,
                                 const SmoothingOptions& options = {});

}  // namespace softmpc
