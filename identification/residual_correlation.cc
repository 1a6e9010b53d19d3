#include "identification/residual_correlation.h"

#include <algorithm>

namespace softmpc {

double CorrelationInflation(const std::vector<Eigen::VectorXd>& series, int max_lag) {
  if (max_lag < 1) return 1.0;
  double r0 = 0;
  for (const auto& s : series) r0 += s.squaredNorm();
  if (!(r0 > 0)) return 1.0;
  double f = 1.0;
  for (int k = 1; k <= max_lag; ++k) {
    double rk = 0;
    for (const auto& s : series) {
      const int n = static_cast<int>(s.size());
      if (n > k) rk += s.head(n - k).dot(s.tail(n - k));
    }
    f += 2.0 * (1.0 - k / (max_lag + 1.0)) * rk / r0;
  }
  return std::max(1.0, f);
}

}  // namespace softmpc
