#include "identification/smoothing.h"

#include <Eigen/QR>
#include <algorithm>
#include <stdexcept>

namespace softmpc {

bool SmoothingOptions::IsValid(std::string* why) const {
  if (!(half_window_s >= 0)) return *why = "half_window_s must be >= 0", false;
  if (min_half_samples < 1) return *why = "min_half_samples must be >= 1", false;
  if (degree < 2) return *why = "degree must be >= 2", false;
  if (2 * min_half_samples + 1 < degree + 1)
    return *why = "2 min_half_samples + 1 must be >= degree + 1", false;
  return true;
}

SmoothedSignal SmoothDerivatives(const Eigen::Ref<const Eigen::VectorXd>& time,
                                 const Eigen::Ref<const Eigen::MatrixXd>& signal,
                                 const SmoothingOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("SmoothingOptions: " + why);
  const int n = static_cast<int>(time.size());
  const int m = static_cast<int>(signal.cols());
  if (signal.rows() != n) throw std::invalid_argument("SmoothDerivatives: size mismatch");
  if (n < options.degree + 1)
    throw std::invalid_argument("SmoothDerivatives: fewer samples than degree + 1");
  SmoothedSignal out;
  out.value.resize(n, m);
  out.d1.resize(n, m);
  out.d2.resize(n, m);
  const int deg = options.degree;
  for (int k = 0; k < n; ++k) {
    int lo = k, hi = k;
    while (lo > 0 && time[k] - time[lo - 1] <= options.half_window_s) --lo;
    while (hi + 1 < n && time[hi + 1] - time[k] <= options.half_window_s) ++hi;
    lo = std::min(lo, std::max(0, k - options.min_half_samples));
    hi = std::max(hi, std::min(n - 1, k + options.min_half_samples));
    // Near the ends, keep the window large enough for the polynomial.
    while (hi - lo < deg + 1 && (lo > 0 || hi < n - 1)) {
      if (lo > 0) --lo;
      if (hi - lo < deg + 1 && hi < n - 1) ++hi;
    }
    const int w = hi - lo + 1;
    // Scaled local time s = (t − t_k)/h keeps the Vandermonde matrix well conditioned.
    double h = std::max(time[hi] - time[k], time[k] - time[lo]);
    if (!(h > 0)) h = 1;
    Eigen::MatrixXd V(w, deg + 1);
    for (int i = 0; i < w; ++i) {
      double s = (time[lo + i] - time[k]) / h;
      double pw = 1;
      for (int d = 0; d <= deg; ++d) V(i, d) = pw, pw *= s;
    }
    Eigen::MatrixXd coef = V.colPivHouseholderQr().solve(signal.middleRows(lo, w));
    out.value.row(k) = coef.row(0);
    out.d1.row(k) = coef.row(1) / h;
    out.d2.row(k) = 2.0 * coef.row(2) / (h * h);
  }
  return out;
}

}  // namespace softmpc
