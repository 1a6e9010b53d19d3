// Correction of least-squares standard deviations for serially correlated residuals.
//
// ceres::Covariance gives (JᵀJ)⁻¹, which, scaled by the residual variance, is the covariance of
// the estimate only for independent residuals. Unmodelled dynamics, input noise filtered through
// the plant, or valve ringing make neighbouring residuals correlated, and the plain figure is then
// too optimistic. The Bartlett-weighted long-run variance factor
//   f = 1 + 2 Σ_{k=1..L} (1 − k/(L+1)) ρ_k,   ρ_k = Σ r_i r_{i+k} / Σ r_i²  (pooled over series)
// scales the variance (std devs by √f, f ≥ 1). It is exact for the mean of a stationary series
// and a good approximation when the Jacobian varies slowly against the residual correlation.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace softmpc {

/// f ≥ 1 for the series (each a run of consecutive residuals), lags 1..max_lag; 1 if max_lag < 1.
double CorrelationInflation(const std::vector<Eigen::VectorXd>& series, int max_lag);

}  // namespace softmpc
