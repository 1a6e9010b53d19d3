// The two plants agree on small-amplitude dynamics: the first natural frequency and damping
// ratio seen by each segment after a small pressure step on it, fitted the same way on both.
//
// The plants differ on purpose: the PCC model lumps a section's mass at its chord midpoint, the
// Bullet chain spreads it along the arc, which halves the segment's own gravity stiffness
// (m g L/6 → m g L/12 about the hanging state), and its short links respond locally before the
// segment bends as a whole. On SoPrA that makes the Bullet arm about 8 % softer near the
// hanging state; the tolerances below are set with that in mind.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <iostream>

#include "plants/bullet_plant.h"
#include "plants/cvode_plant.h"
#include "plants/estimator.h"

namespace softmpc {
namespace {

ArmModel Sopra() { return ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml"); }

constexpr double kDt = 0.002;       // sample period of the response (s)
constexpr double kDuration = 3.0;   // response length (s)
constexpr double kFitStart = 0.15;  // skip the overdamped fast modes (time constants ≤ 0.04 s)

// θx of segment `segment` after a step of `pressure` on its chamber 0 (bending towards +x).
std::vector<double> StepResponse(Plant& plant, const ArmModel& model, int segment,
                                 double pressure) {
  Eigen::VectorXd p = Eigen::VectorXd::Zero(model.num_chambers());
  p[3 * segment] = pressure;
  std::vector<double> y;
  Eigen::VectorXd q(model.nq());
  const int steps = static_cast<int>(std::lround(kDuration / kDt));
  for (int k = 0; k < steps; ++k) {
    EXPECT_EQ(plant.Step(kDt, p), StepStatus::kOk);
    CurvatureFromFrames(model, plant.Measure().frames, q);
    y.push_back(q[2 * model.first_section(segment)]);
  }
  return y;
}

struct Mode {
  double omega_n = 0, zeta = 0, rms = 0;
};

// Least-squares fit of y(t) = c0 + e^{−σt}(c1 cos ωt + c2 sin ωt) for t ≥ kFitStart: linear in c
// for given (σ, ω), searched on successively finer grids.
Mode FitDampedOscillation(const std::vector<double>& y) {
  const int first = static_cast<int>(kFitStart / kDt);
  const int n = static_cast<int>(y.size()) - first;
  Eigen::VectorXd b(n);
  for (int i = 0; i < n; ++i) b[i] = y[first + i];
  auto residual = [&](double sigma, double omega) {
    Eigen::MatrixXd A(n, 3);
    for (int i = 0; i < n; ++i) {
      const double t = (first + i + 1) * kDt;
      const double e = std::exp(-sigma * t);
      A(i, 0) = 1;
      A(i, 1) = e * std::cos(omega * t);
      A(i, 2) = e * std::sin(omega * t);
    }
    const Eigen::VectorXd c = A.colPivHouseholderQr().solve(b);
    return (A * c - b).norm() / std::sqrt(n);
  };
  double s_lo = 0.1, s_hi = 20, w_lo = 1, w_hi = 40;
  double best_s = 0, best_w = 0, best = 1e300;
  for (int level = 0; level < 6; ++level) {
    const int grid = 24;
    for (int i = 0; i <= grid; ++i) {
      for (int j = 0; j <= grid; ++j) {
        const double s = s_lo + (s_hi - s_lo) * i / grid, w = w_lo + (w_hi - w_lo) * j / grid;
        const double r = residual(s, w);
        if (r < best) {
          best = r;
          best_s = s;
          best_w = w;
        }
      }
    }
    const double ds = 2 * (s_hi - s_lo) / grid, dw = 2 * (w_hi - w_lo) / grid;
    s_lo = std::max(0.0, best_s - ds);
    s_hi = best_s + ds;
    w_lo = std::max(0.1, best_w - dw);
    w_hi = best_w + dw;
  }
  Mode m;
  m.omega_n = std::hypot(best_s, best_w);
  m.zeta = best_s / m.omega_n;
  m.rms = best;
  return m;
}

TEST(PlantAgreement, FitRecoversAKnownDampedOscillation) {
  std::vector<double> y;
  const double wn = 9.0, zeta = 0.3, wd = wn * std::sqrt(1 - zeta * zeta);
  for (int k = 1; k <= static_cast<int>(kDuration / kDt); ++k) {
    const double t = k * kDt;
    y.push_back(0.04 - 0.03 * std::exp(-zeta * wn * t) * std::cos(wd * t + 0.3));
  }
  const Mode m = FitDampedOscillation(y);
  EXPECT_NEAR(m.omega_n, wn, 1e-3 * wn);
  EXPECT_NEAR(m.zeta, zeta, 1e-3);
}

TEST(PlantAgreement, SmallStepNaturalFrequencyAndDampingRatioPerSegment) {
  const ArmModel model = Sopra();
  // Near-instant valves, so the step is a mechanical step.
  CvodePlantOptions co;
  co.valves.tau_s = 1e-3;
  co.valves.dead_time_s = 0;
  BulletPlantOptions bo;
  bo.valves = co.valves;
  const double pressure = 3000;  // Pa: about 0.04 rad of bending
  for (int s = 0; s < model.num_segments(); ++s) {
    CvodePlant cvode(model, co);
    BulletPlant bullet(model, bo);
    const Mode a = FitDampedOscillation(StepResponse(cvode, model, s, pressure));
    const Mode b = FitDampedOscillation(StepResponse(bullet, model, s, pressure));
    std::cout << "[ measured ] segment " << s << ": cvode ω_n = " << a.omega_n
              << " rad/s, ζ = " << a.zeta << " (fit rms " << a.rms
              << "); bullet ω_n = " << b.omega_n << " rad/s, ζ = " << b.zeta << " (fit rms "
              << b.rms << "); Δω_n = " << 100 * (b.omega_n / a.omega_n - 1)
              << " %, Δζ = " << 100 * (b.zeta / a.zeta - 1) << " %\n";
    EXPECT_NEAR(b.omega_n / a.omega_n, 1.0, 0.08) << "segment " << s;
    EXPECT_NEAR(b.zeta / a.zeta, 1.0, 0.15) << "segment " << s;
    // The fits explain the responses (amplitude ≈ 0.04 rad).
    EXPECT_LT(a.rms, 2e-3);
    EXPECT_LT(b.rms, 2e-3);
  }
}

}  // namespace
}  // namespace softmpc
