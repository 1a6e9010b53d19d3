// Offline joint-set finder (paper Algorithm 1) and the slack term of the soft-constrained MPC:
// the set excludes the obstacles (checked on fresh samples, not the finder's), contains the
// start, keeps most of the circle away from the obstacle, is deterministic; the slack term is
// the eliminated-slack cost of A q ≤ b + ε, ε ≥ 0.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>

#include "controllers/joint_set.h"
#include "model/arm_data.h"
#include "model/arm_model.h"
#include "model/kinematics.h"
#include "optimal_control/ocp_terms.h"

namespace softmpc {
namespace {

ArmModel Sopra() { return ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml"); }

// The default circle (docs/design.md): radius 0.1 m at z = −0.26 m.
std::vector<Eigen::Vector3d> CirclePoints(int n) {
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    p.emplace_back(0.1 * std::cos(a), 0.1 * std::sin(a), -0.26);
  }
  return p;
}

// Smallest distance from the tip and every segment end to the sphere's surface (< 0: inside).
double Clearance(const ArmModel& model, ArmData& data, const Eigen::VectorXd& q, const Obstacle& s) {
  Kinematics(model, data, q);
  double d = 1e9;
  for (int f : data.frame_of_segment_end)
    d = std::min(d, (data.frames[f].translation() - s.center).norm() - s.radius_m);
  return std::min(d, (data.tip - s.center).norm() - s.radius_m);
}

struct Fixture {
  ArmModel model = Sopra();
  Obstacle sphere = MakeSphere(Eigen::Vector3d(0.0, 0.1, -0.26), 0.025);  // on the circle, a quarter turn in
  std::vector<Eigen::Vector3d> circle = CirclePoints(72);
  Eigen::MatrixXd targets;
  JointSetOptions options;
  Fixture() { targets = TargetConfigurations(model, circle, Eigen::VectorXd::Zero(model.nq()), IkOptions()); }
  JointSet Find() const {
    return FindJointSet(model, {sphere}, Eigen::VectorXd::Zero(model.nq()), targets, options);
  }
};

TEST(JointSetTest, ExcludesTheObstacleContainsTheStartAndMostOfTheCircle) {
  Fixture f;
  const JointSet set = f.Find();
  std::cout << set.Report() << "\n";
  ASSERT_EQ(set.status, JointSetStatus::kFound);
  const int nq = f.model.nq();
  ASSERT_EQ(set.A.rows(), 2 * nq);
  ASSERT_EQ(set.A.cols(), nq);
  EXPECT_TRUE(set.Contains(Eigen::VectorXd::Zero(nq)));
  // Fresh samples of the set (own generator, not the finder's): none inside the obstacle.
  ArmData data = f.model.MakeData();
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> unit(0, 1);
  int inside = 0;
  Eigen::VectorXd q(nq);
  for (int s = 0; s < 20000; ++s) {
    for (int i = 0; i < nq; ++i)
      q[i] = set.q_lower[i] + (set.q_upper[i] - set.q_lower[i]) * unit(rng);
    ASSERT_TRUE(set.Contains(q, 1e-12));
    inside += Clearance(f.model, data, q, f.sphere) < 0;
  }
  EXPECT_EQ(inside, 0);
  // The standard limits do contain configurations inside it (so the check above has teeth).
  int inside_standard = 0;
  for (int s = 0; s < 2000; ++s) {
    for (int i = 0; i < nq; ++i) q[i] = f.options.q_limit_rad * (2 * unit(rng) - 1);
    inside_standard += Clearance(f.model, data, q, f.sphere) < 0;
  }
  EXPECT_GT(inside_standard, 0);
  // Non-trivial: most circle configurations well away from the obstacle are in the set.
  int away = 0, away_in = 0, near_in = 0;
  for (int j = 0; j < f.targets.cols(); ++j) {
    const double c = Clearance(f.model, data, f.targets.col(j), f.sphere);
    if (c > 0.03) {
      ++away;
      away_in += set.Contains(f.targets.col(j));
    }
    if (c < 0) near_in += set.Contains(f.targets.col(j));
  }
  std::cout << "circle configurations away from the obstacle in the set: " << away_in << " of "
            << away << "\n";
  ASSERT_GT(away, 40);
  EXPECT_GE(away_in, 0.6 * away);
  EXPECT_EQ(near_in, 0);
  // Every box face is a real constraint of the polytope: some is strictly inside the limits.
  EXPECT_LT((set.q_upper - set.q_lower).minCoeff(), 2 * f.options.q_limit_rad);
}

TEST(JointSetTest, IsDeterministic) {
  Fixture f;
  f.options.trials = 500;
  const JointSet a = f.Find(), b = f.Find();
  EXPECT_EQ(a.q_lower, b.q_lower);
  EXPECT_EQ(a.q_upper, b.q_upper);
  f.options.seed = 2;
  const JointSet c = f.Find();
  EXPECT_FALSE(a.q_lower == c.q_lower && a.q_upper == c.q_upper);  // the seed matters
}

TEST(JointSetTest, StandardLimitsWithoutObstaclesAndNoSetFromInside) {
  Fixture f;
  const JointSet free = FindJointSet(f.model, {}, Eigen::VectorXd::Zero(f.model.nq()),
                                     Eigen::MatrixXd(), f.options);
  EXPECT_EQ(free.status, JointSetStatus::kStandardLimits);
  EXPECT_DOUBLE_EQ(free.q_upper.maxCoeff(), f.options.q_limit_rad);
  EXPECT_DOUBLE_EQ(free.q_lower.minCoeff(), -f.options.q_limit_rad);
  ArmData data = f.model.MakeData();
  Kinematics(f.model, data, Eigen::VectorXd::Zero(f.model.nq()));
  const JointSet in = FindJointSet(f.model, {MakeSphere(data.tip, 0.02)},
                                   Eigen::VectorXd::Zero(f.model.nq()), Eigen::MatrixXd(), f.options);
  EXPECT_EQ(in.status, JointSetStatus::kStartInCollision);
  EXPECT_FALSE(in.usable());
  JointSetOptions bad;
  bad.min_target_fraction = 1.5;
  EXPECT_FALSE(bad.IsValid(nullptr));
}

}  // namespace
}  // namespace softmpc

namespace softmpc {
namespace {

// The arm as 40 sections per segment, one point per section end: the clearance of a solid from
// the whole arm, independent of the finder's sampling.
struct DenseArm {
  explicit DenseArm(const ArmModel& model)
      : dense([&] {
          ArmParams p = model.params();
          for (auto& s : p.segments) s.sections = 40;
          return ArmModel::FromParams(p);
        }()),
        data(dense.MakeData()) {}
  double Clearance(const Obstacle& o, const Eigen::VectorXd& q) {
    Eigen::VectorXd qd(dense.nq());
    for (int i = 0; i < dense.num_sections(); ++i)
      qd.segment<2>(2 * i) = q.segment<2>(2 * dense.segment_of_section(i)) / 40;
    ArmSamplePoints(dense, data, qd, &points, 1);
    double c = INFINITY;
    for (const ArmPoint& x : points) c = std::min(c, SignedDistance(o, x.position) - x.radius_m);
    return c;
  }
  ArmModel dense;
  ArmData data;
  std::vector<ArmPoint> points;
};

// The least dense clearance over fresh samples of the set's box (own generator).
double WorstClearanceInSet(const ArmModel& model, const Obstacle& o, const JointSet& set,
                           int samples, unsigned seed) {
  DenseArm dense(model);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  Eigen::VectorXd q(model.nq());
  double worst = INFINITY;
  for (int s = 0; s < samples; ++s) {
    for (int i = 0; i < model.nq(); ++i)
      q[i] = set.q_lower[i] + (set.q_upper[i] - set.q_lower[i]) * unit(rng);
    worst = std::min(worst, dense.Clearance(o, q));
  }
  return worst;
}

// A thin plate in the middle of the upper segment, 3 cm from the nearest quarter points (where
// the narrow hole's plate sits at the connector, whose end is always sampled): the finder's
// eighths must see it.
TEST(JointSetTest, AThinPlateBetweenSamplePointsIsStillKeptClear) {
  const ArmModel model = Sopra();
  Obstacle plate;
  plate.shape = Obstacle::Shape::kPlateWithHole;
  plate.center = {0, 0, -0.094};
  plate.radius_m = 0.12;
  plate.hole_radius_m = 0.03;
  plate.half_height_m = 0.002;
  JointSetOptions options;
  options.trials = 300;
  const JointSet set = FindJointSet(model, {plate}, Eigen::VectorXd::Zero(model.nq()),
                                    Eigen::MatrixXd(), options);
  ASSERT_TRUE(set.usable());
  EXPECT_GE(WorstClearanceInSet(model, plate, set, 3000, 99), 0.0);
}

// The narrow hole (config/scenarios/narrow_hole.yaml): a 1 cm plate at the middle connector
// with a 3 cm hole. The set must keep the whole arm clear of the plate, checked on fresh
// samples of the box against the arm as 40 sections per segment (one point per section end, so
// the plate cannot slip between the finder's eighths unnoticed).
TEST(JointSetTest, NarrowHoleSetKeepsTheArmOffThePlateAndLeavesTheLowerSegmentFree) {
  const ArmModel model = Sopra();
  Obstacle plate;
  plate.shape = Obstacle::Shape::kPlateWithHole;
  plate.center = {0, 0, -0.135};
  plate.radius_m = 0.12;
  plate.hole_radius_m = 0.03;
  plate.half_height_m = 0.005;
  std::vector<Eigen::Vector3d> circle;
  for (int i = 0; i < 72; ++i) {
    const double a = 2 * M_PI * i / 72;
    circle.emplace_back(0.05 * std::cos(a), 0.05 * std::sin(a), -0.28);
  }
  const int nq = model.nq();
  const Eigen::MatrixXd targets =
      TargetConfigurations(model, circle, Eigen::VectorXd::Zero(nq), IkOptions());
  const JointSet set =
      FindJointSet(model, {plate}, Eigen::VectorXd::Zero(nq), targets, JointSetOptions());
  std::cout << set.Report() << "\n";
  ASSERT_EQ(set.status, JointSetStatus::kFound);

  EXPECT_GE(WorstClearanceInSet(model, plate, set, 5000, 4321), 0.0);
  DenseArm dense(model);
  std::mt19937 rng(4321);
  std::uniform_real_distribution<double> unit(0, 1);
  Eigen::VectorXd q(nq);
  auto clearance = [&](const Eigen::VectorXd& x) { return dense.Clearance(plate, x); };
  // Teeth: the standard limits hold configurations through the plate.
  int through = 0;
  for (int s = 0; s < 500; ++s) {
    for (int i = 0; i < nq; ++i) q[i] = JointSetOptions().q_limit_rad * (2 * unit(rng) - 1);
    through += clearance(q) < 0;
  }
  EXPECT_GT(through, 100);
  // The restriction is the upper segment's: its box is narrow, the lower one keeps its limits
  // (the circle is its work; the closed loop through the hole is RealRuns.SoftMpcTracksThrough...).
  const Eigen::VectorXd width = set.q_upper - set.q_lower;
  EXPECT_LT(width.head<2>().maxCoeff(), 0.25) << width.transpose();
  EXPECT_DOUBLE_EQ(width.tail<2>().minCoeff(), 2 * JointSetOptions().q_limit_rad);
  // ... and the lower segment reaches the whole circle from inside the set (what the xy plots
  // draw as the reachable part), but not a point that needs the upper segment bent.
  ArmData small = model.MakeData();
  Eigen::VectorXd warm;
  int reached = 0;
  for (const auto& p : circle) {
    const bool ok = ReachableInSet(model, small, set, p, 0.002, &warm);
    reached += ok;
    if (ok) {
      EXPECT_TRUE(set.Contains(warm, 1e-12));
      Kinematics(model, small, warm);
      EXPECT_LE((small.tip - p).norm(), 0.002);
    }
  }
  EXPECT_EQ(reached, 72);
  const Eigen::Vector3d far(0.14, 0, -0.24);
  JointSet standard = set;
  standard.q_lower.setConstant(-JointSetOptions().q_limit_rad);
  standard.q_upper.setConstant(JointSetOptions().q_limit_rad);
  warm.resize(0);
  EXPECT_FALSE(ReachableInSet(model, small, set, far, 0.002, &warm));
  warm.resize(0);
  EXPECT_TRUE(ReachableInSet(model, small, standard, far, 0.002, &warm));
}

}  // namespace
}  // namespace softmpc
