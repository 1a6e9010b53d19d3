// Smooth functions of the bending angle θ, evaluated through θ² so that they and all their
// derivatives are exact at the straight configuration. Templated on the scalar so the same
// code gives values (double) and derivatives (Eigen::AutoDiffScalar).
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace softmpc::pcc {

/// Below this θ², a series replaces the closed form (its first omitted term is < 1e-22).
inline constexpr double kSeriesThetaSquared = 1e-6;

/// sin(x)/x as a function of s = x².
template <typename T>
T SincOfSquare(const T& s) {
  using std::sin;
  using std::sqrt;
  if (s < T(kSeriesThetaSquared)) return T(1.0) - s / 6.0 + s * s / 120.0;
  const T x = sqrt(s);
  return sin(x) / x;
}

/// Rotation exp([u]×) for u = (u1, u2, 0) (no z component), via Rodrigues with
/// a = sin|u|/|u| and b = (1 − cos|u|)/|u|² = ½ sinc²(|u|/2), both smooth in |u|².
template <typename T>
Eigen::Matrix<T, 3, 3> PlanarAxisRotation(const T& u1, const T& u2) {
  const T n = u1 * u1 + u2 * u2;
  const T a = SincOfSquare(n);
  const T h = SincOfSquare(T(n / 4.0));
  const T b = T(0.5) * h * h;
  Eigen::Matrix<T, 3, 3> R;
  R(0, 0) = T(1.0) - b * u2 * u2;
  R(0, 1) = b * u1 * u2;
  R(0, 2) = a * u2;
  R(1, 0) = b * u1 * u2;
  R(1, 1) = T(1.0) - b * u1 * u1;
  R(1, 2) = -a * u1;
  R(2, 0) = -a * u2;
  R(2, 1) = a * u1;
  R(2, 2) = T(1.0) - b * n;
  return R;
}

/// The PCC section of arc length L at curvature (θx, θy): rotation vector ω = (θy, −θx, 0),
/// R = exp([ω]×), R_half = exp(½[ω]×), chord ℓ = L·sinc(θ/2), tip t = R_half·(0, 0, −ℓ).
template <typename T>
void Section(double length, const T& tx, const T& ty, Eigen::Matrix<T, 3, 3>* R,
             Eigen::Matrix<T, 3, 3>* R_half, T* chord, Eigen::Matrix<T, 3, 1>* tip) {
  *R = PlanarAxisRotation<T>(ty, T(-tx));
  *R_half = PlanarAxisRotation<T>(T(0.5 * ty), T(-0.5 * tx));
  const T s = tx * tx + ty * ty;
  *chord = T(length) * SincOfSquare(T(s / 4.0));
  *tip = R_half->col(2) * T(-*chord);
}

}  // namespace softmpc::pcc
