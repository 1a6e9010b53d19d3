// StateEstimator: exact recovery of q from exact PCC frames, and the filtered derivative.
#include "plants/estimator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include "model/arm_data.h"
#include "model/kinematics.h"

namespace softmpc {
namespace {

ArmModel Sopra() { return ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml"); }

Measurement FramesOf(const ArmModel& model, const Eigen::VectorXd& q, double t = 0) {
  ArmData data = model.MakeData();
  Kinematics(model, data, q);
  Measurement m;
  m.time_s = t;
  m.frames.push_back(data.frames[0]);
  for (int s = 0; s < model.num_segments(); ++s)
    m.frames.push_back(data.frames[data.frame_of_segment_end[s]]);
  return m;
}

TEST(Estimator, RecoversQExactlyFromPccFramesIncludingStraightAndLargeBending) {
  const ArmModel model = Sopra();
  std::vector<Eigen::Vector4d> cases = {
      Eigen::Vector4d::Zero(),
      Eigen::Vector4d(1e-9, -2e-9, 3e-10, 0),
      Eigen::Vector4d(0.3, -0.2, 0.1, 0.5),
      Eigen::Vector4d(-1.5, 1.2, 2.0, -0.7),
      Eigen::Vector4d(2.8, 0.0, 0.0, -2.9),    // close to π
      Eigen::Vector4d(-2.0, -1.9, 1.7, 2.2)};  // |θ| ≈ 2.76 and 2.79 rad
  for (const Eigen::Vector4d& q : cases) {
    Eigen::VectorXd est(4);
    CurvatureFromFrames(model, FramesOf(model, q).frames, est);
    EXPECT_LT((est - q).cwiseAbs().maxCoeff(), 1e-12)
        << "q = " << q.transpose() << " est = " << est.transpose();
  }
}

TEST(Estimator, DistributesSegmentCurvatureOverItsSections) {
  ArmParams p = Sopra().params();
  p.segments[0].sections = 3;
  p.segments[1].sections = 2;
  const ArmModel model = ArmModel::FromParams(p);
  ASSERT_EQ(model.nq(), 10);
  // Constant curvature along each segment: every section of a segment has the same q.
  Eigen::VectorXd q(10);
  const Eigen::Vector2d s0(0.4, -0.9), s1(-0.6, 0.35);
  q << s0, s0, s0, s1, s1;
  Eigen::VectorXd est(10);
  CurvatureFromFrames(model, FramesOf(model, q).frames, est);
  EXPECT_LT((est - q).cwiseAbs().maxCoeff(), 1e-12) << est.transpose();
}

// A segment of 2 sections is determined by its end pose relative to its base (4 unknowns; the
// pose's twist is only second order in the curvature, so 5 equations count): the fit recovers
// sections of different curvature exactly, where the split of the end rotation alone (the fit's
// start) is off by their difference. With 3 or 5 sections the pose cannot determine them, but
// the estimate still reproduces the measured frames.
TEST(Estimator, FitsTheSectionsOfASegmentToItsEndPose) {
  ArmParams p = Sopra().params();
  p.segments[0].sections = 2;
  p.segments[1].sections = 2;
  const ArmModel model = ArmModel::FromParams(p);
  ASSERT_EQ(model.nq(), 8);
  std::srand(7);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd q = 0.6 * Eigen::VectorXd::Random(8);
    const Measurement m = FramesOf(model, q);
    Eigen::VectorXd est(8);
    CurvatureFromFrames(model, m.frames, est);
    EXPECT_LT((est - q).cwiseAbs().maxCoeff(), 1e-9) << "q = " << q.transpose()
                                                     << "\nest = " << est.transpose();
    // The constant-curvature split of the rotation is not the answer: the case needs the fit.
    const Eigen::Vector2d mean0 = 0.5 * (q.segment<2>(0) + q.segment<2>(2));
    EXPECT_GT((q.segment<2>(0) - mean0).norm(), 1e-2);
  }
  // The workspace form and the estimator give the same numbers.
  const Eigen::VectorXd q = 0.5 * Eigen::VectorXd::Random(8);
  Eigen::VectorXd a(8), b(8);
  CurvatureFitWorkspace w(model);
  CurvatureFromFrames(model, FramesOf(model, q).frames, a);
  CurvatureFromFrames(model, FramesOf(model, q).frames, b, &w);
  EXPECT_EQ(a, b);
  StateEstimator e(model);
  e.Update(FramesOf(model, q));
  EXPECT_EQ(e.q(), a);

  p.segments[0].sections = 3;
  p.segments[1].sections = 5;
  const ArmModel many = ArmModel::FromParams(p);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd q5 = 0.4 * Eigen::VectorXd::Random(many.nq());
    const Measurement m5 = FramesOf(many, q5);
    Eigen::VectorXd est5(many.nq());
    CurvatureFromFrames(many, m5.frames, est5);
    const Measurement again = FramesOf(many, est5);
    for (std::size_t f = 0; f < m5.frames.size(); ++f) {
      EXPECT_LT((again.frames[f].translation() - m5.frames[f].translation()).norm(), 1e-10) << f;
      EXPECT_LT((again.frames[f].linear() - m5.frames[f].linear()).norm(), 1e-10) << f;
    }
  }
}

TEST(Estimator, FilteredDerivativeTracksARampAndStartsAtZero) {
  const ArmModel model = Sopra();
  EstimatorOptions o;
  o.derivative_cutoff_hz = 10;
  StateEstimator est(model, o);
  const Eigen::Vector4d rate(0.5, -0.25, 1.0, 0.0);
  const double dt = 0.01;
  est.Update(FramesOf(model, Eigen::Vector4d::Zero(), 0));
  EXPECT_EQ(est.dq(), Eigen::VectorXd::Zero(4));
  // After k steps of a ramp the filter output is rate (1 − a^k), a = exp(−2π f_c dt).
  const double a = std::exp(-2 * M_PI * 10 * dt);
  for (int k = 1; k <= 30; ++k) {
    est.Update(FramesOf(model, rate * (k * dt), k * dt));
    EXPECT_LT((est.dq() - rate * (1 - std::pow(a, k))).cwiseAbs().maxCoeff(), 1e-8) << k;
  }
  EXPECT_LT((est.q() - rate * 0.3).cwiseAbs().maxCoeff(), 1e-12);
  // The same sample again changes nothing.
  const Eigen::VectorXd dq = est.dq();
  est.Update(FramesOf(model, rate * 0.3, 0.3));
  EXPECT_EQ(est.dq(), dq);
  EXPECT_THROW(est.Update(Measurement{}), std::invalid_argument);
}

// velocity: frames differentiates each measurement's two frame sets, nothing else: the rate is
// (q − q_before)/Δ whatever came before (a jump between measurements, the first measurement);
// a measurement without previous frames is refused, a broken previous frame rejected.
TEST(Estimator, FrameVelocityIsTheDifferenceOfEachMeasurementsTwoFrameSets) {
  const ArmModel model = Sopra();
  EstimatorOptions o;
  o.velocity = EstimatorOptions::Velocity::kFrames;
  StateEstimator est(model, o);
  auto measured = [&](const Eigen::Vector4d& q, const Eigen::Vector4d& before, double interval,
                      double t) {
    Measurement m = FramesOf(model, q, t);
    m.previous_frames = FramesOf(model, before).frames;
    m.previous_interval_s = interval;
    return m;
  };
  const Eigen::Vector4d q0(0.3, -0.2, 0.1, 0.5), d(0.004, -0.001, 0.0025, -0.003);
  est.Update(measured(q0, q0 - d, 0.01, 0));  // the first measurement has its rate too
  EXPECT_LT((est.dq() - d / 0.01).cwiseAbs().maxCoeff(), 1e-8);
  const Eigen::Vector4d q1(-0.6, 0.4, 0.9, -0.2);  // far from q0: no memory of it
  est.Update(measured(q1, q1 + d, 0.02, 1.0 / 15));
  EXPECT_LT((est.dq() + d / 0.02).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((est.q() - q1).cwiseAbs().maxCoeff(), 1e-12);
  // Against the steps' difference, which would give (q1 − q0) · 15.
  StateEstimator steps(model);
  steps.Update(FramesOf(model, q0, 0));
  steps.Update(FramesOf(model, q1, 1.0 / 15));
  EXPECT_GT((steps.dq() - est.dq()).norm(), 1.0);

  Measurement broken = measured(q0, q0 - d, 0.01, 0.2);
  broken.previous_frames[1].translation().x() = NAN;
  const Eigen::VectorXd dq = est.dq();
  EXPECT_FALSE(est.Update(broken));
  EXPECT_EQ(est.dq(), dq);
  EXPECT_THROW(est.Update(FramesOf(model, q0, 0.3)), std::invalid_argument);  // none
  EXPECT_THROW(est.Update(measured(q0, q0, 0.0, 0.3)), std::invalid_argument);  // no interval
}

}  // namespace
}  // namespace softmpc
