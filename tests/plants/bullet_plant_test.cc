// BulletPlant: constant curvature under a uniform moment, statics against the PCC model,
// obstacles, determinism, exact restore, command sanitising.
#include "plants/bullet_plant.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <limits>

#include "model/actuation.h"
#include "model/arm_data.h"
#include "model/kinematics.h"
#include "model/statics.h"
#include "plants/estimator.h"

namespace softmpc {
namespace {

ArmModel Sopra() { return ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml"); }

ArmModel SopraWithoutGravity() {
  ArmParams p = Sopra().params();
  p.gravity_mps2 = 0;
  return ArmModel::FromParams(p, "sopra without gravity");
}

Eigen::VectorXd TestPressures() {
  Eigen::VectorXd p(6);
  p << 30000, 0, 10000, 0, 25000, 5000;
  return p;
}

Eigen::VectorXd EstimatedQ(const ArmModel& model, BulletPlant& plant) {
  Eigen::VectorXd q(model.nq());
  CurvatureFromFrames(model, plant.Measure().frames, q);
  return q;
}

TEST(BulletPlant, TotalMassAndLayoutMatchTheArm) {
  const ArmModel model = Sopra();
  BulletPlant plant(model);
  double mass = 0;
  for (const auto& s : model.params().segments) mass += s.mass_kg + s.connector_mass_kg;
  EXPECT_NEAR(plant.total_mass(), mass, 1e-12);
  // Per segment: half-link, 8 bending links, connector.
  EXPECT_EQ(plant.num_links(), 2 * (1 + 8 + 1));
  // Straight at rest: the tip is at −(L1 + c1 + L2 + c2) on z.
  const Measurement& m = plant.Measure();
  EXPECT_NEAR(m.frames[2].translation().z(), -(0.125 + 0.02 + 0.125 + 0.02), 1e-12);
  EXPECT_NEAR(m.frames[1].translation().z(), -(0.125 + 0.02), 1e-12);
}

// PCC prediction without gravity: k_s q_s = a_s C p_s.
Eigen::Vector4d PccWithoutGravity(const ArmModel& model, const Eigen::VectorXd& p) {
  Eigen::VectorXd u(4);
  ChamberToPseudo(model, p, u);
  Eigen::Vector4d q;
  for (int s = 0; s < 2; ++s) {
    const auto& seg = model.params().segments[s];
    q.segment<2>(2 * s) =
        seg.actuation_gain_nm_per_pa * u.segment<2>(2 * s) / seg.stiffness_nm_per_rad;
  }
  return q;
}

double JointSpread(const BulletPlant& plant, int s) {
  const auto joints = plant.JointRotations(s);
  double spread = 0;
  for (const auto& w : joints) spread = std::max(spread, (w - joints[0]).cwiseAbs().maxCoeff());
  return spread;
}

TEST(BulletPlant, BendsIntoConstantCurvatureUnderPressureWithoutGravity) {
  const ArmModel model = SopraWithoutGravity();
  BulletPlantOptions o;
  o.mismatch.damping_scale = 2;  // settles faster (ζ ≈ 0.3 … 0.8); statics do not depend on damping
  BulletPlant plant(model, o);
  const Eigen::VectorXd p = TestPressures();
  const Eigen::Vector4d q_pcc = PccWithoutGravity(model, p);
  plant.Reset(plant.RestState(Eigen::VectorXd::Zero(4), p));
  for (int k = 0; k < 300; ++k)
    ASSERT_EQ(plant.Step(0.01, p), StepStatus::kOk);  // 3 s from straight
  const Eigen::VectorXd q = EstimatedQ(model, plant);
  std::cout << "[ measured ] no gravity: q_bullet = " << q.transpose()
            << ", q_pcc = " << q_pcc.transpose() << ", max error "
            << (q - q_pcc).cwiseAbs().maxCoeff() << " rad\n";
  EXPECT_LT((q - q_pcc).cwiseAbs().maxCoeff(), 1e-3);
  for (int s = 0; s < 2; ++s) {
    const auto joints = plant.JointRotations(s);
    ASSERT_EQ(joints.size(), 8u);
    const double spread = JointSpread(plant, s);
    std::cout << "[ measured ] segment " << s << ": joint rotation spread " << spread << " rad of "
              << joints[0].norm() << " rad per joint\n";
    EXPECT_LT(spread, 1e-4);
    EXPECT_NEAR(joints[0].norm() * 8, q_pcc.segment<2>(2 * s).norm(), 1e-3);
  }
  // The PCC shape is an exact equilibrium of the chain: started there, it stays.
  plant.Reset(plant.RestState(q_pcc, p));
  for (int k = 0; k < 50; ++k) ASSERT_EQ(plant.Step(0.01, p), StepStatus::kOk);
  EXPECT_LT((EstimatedQ(model, plant) - q_pcc).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_LT(JointSpread(plant, 0), 1e-8);
  EXPECT_LT(JointSpread(plant, 1), 1e-8);
  // And its tip is where exact PCC kinematics puts it, up to the midpoint-rule discretisation.
  ArmData data = model.MakeData();
  Kinematics(model, data, q_pcc);
  const double tip_error = (plant.Measure().frames[2].translation() - data.tip).norm();
  std::cout << "[ measured ] no gravity: tip error vs PCC " << tip_error * 1e3 << " mm\n";
  EXPECT_LT(tip_error, 1e-3);
}

TEST(BulletPlant, SeveralSectionsPerSegmentMapToTheSameChain) {
  ArmParams params = SopraWithoutGravity().params();
  params.segments[0].sections = 2;
  params.segments[1].sections = 4;
  const ArmModel model = ArmModel::FromParams(params, "sopra 2+4 sections, no gravity");
  BulletPlant plant(model);
  const Eigen::VectorXd p = TestPressures();
  // Each section of segment s bends by a_s C p_s / (S k_s): constant curvature, an equilibrium.
  Eigen::VectorXd u(4), q(model.nq());
  ChamberToPseudo(model, p, u);
  for (int i = 0; i < model.num_sections(); ++i) {
    const int s = model.segment_of_section(i);
    const auto& seg = model.params().segments[s];
    q.segment<2>(2 * i) = seg.actuation_gain_nm_per_pa * u.segment<2>(2 * s) /
                          (seg.sections * seg.stiffness_nm_per_rad);
  }
  plant.Reset(plant.RestState(q, p));
  for (int k = 0; k < 30; ++k) ASSERT_EQ(plant.Step(0.01, p), StepStatus::kOk);
  // Each segment end's rotation is the whole segment's bending (read through the one-section
  // model, whose estimate is the rotation's; the several-section fit would also weigh in the
  // links' chords, which are not the arcs).
  ArmParams one = params;
  for (auto& seg : one.segments) seg.sections = 1;
  const ArmModel coarse = ArmModel::FromParams(one, "sopra, 1 section per segment");
  Eigen::VectorXd est(coarse.nq());
  CurvatureFromFrames(coarse, plant.Measure().frames, est);
  for (int i = 0; i < model.num_sections(); ++i) {
    const int s = model.segment_of_section(i);
    EXPECT_LT((est.segment<2>(2 * s) / params.segments[s].sections - q.segment<2>(2 * i))
                  .cwiseAbs()
                  .maxCoeff(),
              1e-7)
        << "section " << i << ": " << est.transpose() << "\n" << q.transpose();
  }
}

TEST(BulletPlant, SettlesNearThePccStaticEquilibriumWithGravity) {
  const ArmModel model = Sopra();
  BulletPlantOptions o;
  o.mismatch.damping_scale = 5;
  BulletPlant plant(model, o);
  const Eigen::VectorXd p = TestPressures();
  plant.Reset(plant.RestState(Eigen::VectorXd::Zero(4), p));
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < 300; ++k) ASSERT_EQ(plant.Step(0.01, p), StepStatus::kOk);  // 3 s
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  Eigen::VectorXd u(4), q_static = Eigen::VectorXd::Zero(4);
  ChamberToPseudo(model, p, u);
  ArmData data = model.MakeData();
  ASSERT_TRUE(SolveStaticEquilibrium(model, data, u, q_static).converged);
  Kinematics(model, data, q_static);
  const Eigen::Vector3d tip = plant.Measure().frames[2].translation();
  const double err = (tip - data.tip).norm();
  const double reach = 0.29;  // arm length including connectors
  std::cout << "[ measured ] gravity: tip bullet " << tip.transpose() << " vs PCC "
            << data.tip.transpose() << ": error " << err * 1e3 << " mm = " << 100 * err / reach
            << " % of arm length; q est " << EstimatedQ(model, plant).transpose() << " vs "
            << q_static.transpose() << "; real-time factor " << 3.0 / wall << "\n";
  EXPECT_LT(err / reach, 0.03);
}

// Smallest distance between the obstacle and any link's capsule (negative: penetration),
// sampled along the capsule axes.
double Clearance(BulletPlant& plant, const Obstacle& o) {
  const auto frames = plant.LinkFrames();
  double clearance = 1e9;
  for (int i = 0; i < plant.num_links(); ++i) {
    const double len = plant.link_length(i);
    if (len <= 0) continue;
    const Eigen::Vector3d axis = frames[i].linear() * Eigen::Vector3d::UnitZ();
    for (int k = 0; k <= 10; ++k) {
      const Eigen::Vector3d p = frames[i].translation() + (-0.5 + 0.1 * k) * len * axis;
      clearance = std::min(clearance, SignedDistance(o, p) - plant.link_radius(i));
    }
  }
  return clearance;
}

class BulletObstacle : public ::testing::TestWithParam<Obstacle::Shape> {};

TEST_P(BulletObstacle, StopsTheArmWithContactsAndNoPassThrough) {
  const ArmModel model = Sopra();
  // Free motion under this pressure swings the tip towards +x, to x ≈ 0.16 m; the obstacle is
  // in the way, 7 cm out at the height of the lower segment.
  Obstacle o;
  o.shape = GetParam();
  o.center = Eigen::Vector3d(0.07, 0, -0.27);
  o.radius_m = 0.03;
  o.half_extents_m = Eigen::Vector3d(0.03, 0.05, 0.03);
  o.half_height_m = 0.03;
  if (o.shape == Obstacle::Shape::kPlateWithHole) {
    // The arm hangs through a 3 cm hole at the middle connector; the swing presses the upper
    // segment against the rim.
    o.center = Eigen::Vector3d(0, 0, -0.135);
    o.radius_m = 0.15;
    o.hole_radius_m = 0.03;
    o.half_height_m = 0.005;
  }
  BulletPlantOptions with;
  with.obstacles.push_back(o);
  BulletPlant plant(model, with);
  BulletPlant free(model);
  Eigen::VectorXd p = Eigen::VectorXd::Zero(6);
  p[0] = 50000;
  p[3] = 50000;
  bool touched = false;
  double min_clearance = 1e9, min_free_clearance = 1e9, max_depth = 0;
  for (int k = 0; k < 150; ++k) {  // 1.5 s
    ASSERT_EQ(plant.Step(0.01, p), StepStatus::kOk);
    ASSERT_EQ(free.Step(0.01, p), StepStatus::kOk);
    for (const Contact& c : plant.contacts()) {
      touched = true;
      EXPECT_EQ(c.obstacle, 0);
      EXPECT_GE(c.depth_m, 0);
      EXPECT_GE(c.link, 0);
      EXPECT_LT(c.link, plant.num_links());
      max_depth = std::max(max_depth, c.depth_m);
    }
    min_clearance = std::min(min_clearance, Clearance(plant, o));
    min_free_clearance = std::min(min_free_clearance, Clearance(free, o));
  }
  const double free_tip_x = free.Measure().frames[2].translation().x();
  const double tip_x = plant.Measure().frames[2].translation().x();
  std::cout << "[ measured ] obstacle " << static_cast<int>(o.shape) << ": min clearance "
            << min_clearance * 1e3 << " mm, max reported depth " << max_depth * 1e3 << " mm, tip x "
            << tip_x << " m (free " << free_tip_x << " m)\n";
  EXPECT_TRUE(touched);
  EXPECT_GT(min_clearance, -0.004);  // at most a few mm of penetration, never through
  EXPECT_LT(max_depth, 0.004);
  EXPECT_LT(min_free_clearance, -0.015);  // without collision the arm would pass through it
  EXPECT_LT(tip_x, free_tip_x - 0.03);
  EXPECT_FALSE(plant.contacts().empty());  // still pressed against it
  EXPECT_TRUE(free.contacts().empty());
}

INSTANTIATE_TEST_SUITE_P(Shapes, BulletObstacle,
                         ::testing::Values(Obstacle::Shape::kSphere, Obstacle::Shape::kBox,
                                           Obstacle::Shape::kCylinder,
                                           Obstacle::Shape::kPlateWithHole));

TEST(BulletPlant, TipForceBendsTheArmLikeTheModel) {
  const ArmModel model = Sopra();
  BulletPlantOptions o;
  o.mismatch.damping_scale = 5;
  BulletPlant plant(model, o);
  const Eigen::Vector3d f(0.3, -0.2, 0.1);
  EXPECT_TRUE(plant.SetTipForce(f));
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(6);
  for (int k = 0; k < 300; ++k) ASSERT_EQ(plant.Step(0.01, zero), StepStatus::kOk);  // 3 s
  // The model's static equilibrium K q + g(q) = J_tip(q)ᵀ f, by fixed-point iteration on J.
  ArmData data = model.MakeData();
  Eigen::VectorXd q = Eigen::VectorXd::Zero(4), u = Eigen::VectorXd::Zero(4);
  for (int it = 0; it < 100; ++it) {
    Kinematics(model, data, q);
    const Eigen::VectorXd tau = data.tip_jacobian.transpose() * f;
    ASSERT_TRUE(SolveStaticEquilibrium(model, data, u, q, {}, tau).converged);
  }
  Kinematics(model, data, q);
  const Eigen::Vector3d tip = plant.Measure().frames[2].translation();
  const double err = (tip - data.tip).norm();
  std::cout << "[ measured ] tip force: tip bullet " << tip.transpose() << " vs model "
            << data.tip.transpose() << ": error " << err * 1e3 << " mm\n";
  EXPECT_GT(data.tip.x(), 0.02);
  // The chain is softer under gravity than the lumped-mass PCC model (see plant_agreement_test).
  EXPECT_LT(err / 0.29, 0.04);
}

std::vector<Eigen::VectorXd> RunSeries(BulletPlant& plant, int steps, double t_switch) {
  std::vector<Eigen::VectorXd> series;
  Eigen::VectorXd p(6);
  for (int k = 0; k < steps; ++k) {
    const double t = plant.time();
    p << 20000 + 10000 * std::sin(7 * t), 0, 5000, t < t_switch ? 0.0 : 30000.0, 10000, 0;
    EXPECT_EQ(plant.Step(1.0 / 30, p), StepStatus::kOk);
    const Measurement& m = plant.Measure();
    Eigen::VectorXd row(1 + 3 + 3 + 9 + 6);
    row << m.time_s, m.frames[1].translation(), m.frames[2].translation(),
        Eigen::Map<const Eigen::Matrix<double, 9, 1>>(m.frames[2].linear().data()),
        m.chamber_pressures;
    series.push_back(row);
  }
  return series;
}

TEST(BulletPlant, SameSeedIdenticalSeriesAndRestoredStateContinuesExactly) {
  BulletPlantOptions o;
  o.sensor.position_noise_m = 5e-4;
  o.sensor.pressure_noise_pa = 100;
  o.sensor.seed = 77;
  BulletPlant a(Sopra(), o), b(Sopra(), o);
  a.SetTipForce(Eigen::Vector3d(0.02, 0.01, 0));
  b.SetTipForce(Eigen::Vector3d(0.02, 0.01, 0));
  const auto sa = RunSeries(a, 12, 0.35), sb = RunSeries(b, 12, 0.35);
  for (size_t k = 0; k < sa.size(); ++k) ASSERT_EQ(sa[k], sb[k]) << k;
  // a is at 0.4 s, with the 0.35 s command change still in the delay line.
  const PlantState checkpoint = a.state();
  const auto original = RunSeries(a, 10, 0.0);
  BulletPlant c(Sopra(), o);
  c.Reset(checkpoint);
  EXPECT_EQ(c.tip_force(), Eigen::Vector3d(0.02, 0.01, 0));
  const auto restored = RunSeries(c, 10, 0.0);
  for (size_t k = 0; k < original.size(); ++k) ASSERT_EQ(original[k], restored[k]) << k;
  o.sensor.seed = 78;
  BulletPlant d(Sopra(), o);
  d.SetTipForce(Eigen::Vector3d(0.02, 0.01, 0));
  EXPECT_NE(RunSeries(d, 3, 0.35)[2], sa[2]);
}

// Steps of 0.2 s, five times the 0.04 s dead time, so that a command reaches the physics before
// the checks: an unsanitised NaN would be in the frames, an unclamped 1e7 Pa in the pressures.
TEST(BulletPlant, RejectsNonFiniteCommandsAndClamps) {
  BulletPlant a(Sopra()), b(Sopra());
  const Eigen::VectorXd p = Eigen::VectorXd::Constant(6, 20000);
  ASSERT_EQ(a.Step(0.2, p), StepStatus::kOk);
  ASSERT_EQ(b.Step(0.2, p), StepStatus::kOk);
  Eigen::VectorXd bad = p;
  bad[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(a.Step(0.2, bad), StepStatus::kCommandRejected);
  bad[0] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(a.Step(0.2, bad), StepStatus::kCommandRejected);
  // Rejected: the previous command held for the step, exactly as if it had been sent again.
  ASSERT_EQ(b.Step(0.2, p), StepStatus::kOk);
  ASSERT_EQ(b.Step(0.2, p), StepStatus::kOk);
  EXPECT_TRUE(a.Measure().frames.back().matrix().allFinite());
  EXPECT_EQ(a.Measure().frames[2].matrix(), b.Measure().frames[2].matrix());
  EXPECT_EQ(a.Measure().chamber_pressures, b.Measure().chamber_pressures);
  // Out of range: clamped to [0, p_max], identical to commanding the clamped values.
  BulletPlant c(Sopra()), d(Sopra());
  Eigen::VectorXd wild(6), clamped(6);
  wild << -1e5, 1e7, 30000, -1, 65000, 70000;
  clamped << 0, 65000, 30000, 0, 65000, 65000;
  ASSERT_EQ(c.Step(0.3, wild), StepStatus::kOk);
  ASSERT_EQ(d.Step(0.3, clamped), StepStatus::kOk);
  EXPECT_EQ(c.Measure().frames.back().matrix(), d.Measure().frames.back().matrix());
  EXPECT_LE(c.Measure().chamber_pressures.maxCoeff(), 65000.0);
  EXPECT_GE(c.Measure().chamber_pressures.minCoeff(), 0.0);
  EXPECT_GT(c.Measure().chamber_pressures[1], 60000.0);  // the 1e7 Pa command did arrive
}

}  // namespace
}  // namespace softmpc
