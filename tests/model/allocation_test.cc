// A model update at a new (q, q̇) allocates nothing: every operator new in this binary is counted.
#include <gtest/gtest.h>

#include "tests/common/allocation_counter.h"

#include <atomic>
#include <cstdlib>
#include <new>
#include <set>

#include "model/dynamics.h"
#include "model/kinematics.h"
#include "model/linear_model.h"
#include "tests/model/test_arms.h"

namespace softmpc {
namespace {

TEST(Allocation, ModelUpdateAllocatesNothing) {
  for (int segments : {2, 4}) {
    ArmModel model = testing::MakeArm(segments, 2);
    ArmData data = model.MakeData();
    std::mt19937_64 rng(40);
    std::vector<Eigen::VectorXd> qs, dqs;
    for (int i = 0; i < 10; ++i) {
      qs.push_back(testing::RandomVector(rng, model.nq(), 1.0));
      dqs.push_back(testing::RandomVector(rng, model.nq(), 1.0));
    }
    Eigen::VectorXd u = Eigen::VectorXd::Constant(model.nu(), 1e3), ddq(model.nq()), none;
    UpdateModel(model, data, qs[0], dqs[0]);  // warm-up
    long kin = 0, dyn = 0, fwd = 0;
    for (int i = 0; i < 10; ++i) {
      long before = testing::AllocationCount();
      Kinematics(model, data, qs[i]);
      kin += testing::AllocationCount() - before;
      before = testing::AllocationCount();
      Dynamics(model, data, qs[i], dqs[i]);
      dyn += testing::AllocationCount() - before;
      before = testing::AllocationCount();
      ForwardDynamics(model, data, qs[i], dqs[i], u, none, ddq);
      fwd += testing::AllocationCount() - before;
    }
    EXPECT_EQ(kin, 0) << "Kinematics, " << segments << " segments";
    EXPECT_EQ(dyn, 0) << "Dynamics, " << segments << " segments";
    EXPECT_EQ(fwd, 0) << "ForwardDynamics, " << segments << " segments";
    // The counter works: a fresh vector allocates.
    const long probe = testing::AllocationCount();
    Eigen::VectorXd fresh(100);
    fresh.setZero();
    EXPECT_GT(testing::AllocationCount(), probe);
  }
}

// The linear model reuses its workspace (linear_model.h): linearising at a new state allocates
// nothing once the outputs have their sizes, with the gravity term, the pressure states and the
// disturbance input all on; nor does holding it over a sample time (the matrix exponential keeps
// its buffers in the workspace).
TEST(Allocation, LinearizeAndDiscretizeAllocateNothing) {
  ArmModel model = testing::MakeArm(2, 1);
  ArmData data = model.MakeData();
  LinearModelOptions o;
  o.linearize_gravity = true;
  o.pressure_states = true;
  o.disturbance_input = true;
  LinearModelWorkspace ws(model, o);
  LinearModel lin, disc;
  std::mt19937_64 rng(41);
  std::vector<Eigen::VectorXd> qs;
  for (int i = 0; i < 10; ++i) qs.push_back(testing::RandomVector(rng, model.nq(), 0.5));
  const Eigen::VectorXd dq = Eigen::VectorXd::Constant(model.nq(), 0.1);
  UpdateModel(model, data, qs[0], dq);  // warm-up: outputs reach their sizes
  Linearize(model, data, ws, &lin);
  DiscretizeLinearized(lin, 0.05, ws, &disc);
  long linearize = 0, discretize = 0;
  for (int i = 0; i < 10; ++i) {
    UpdateModel(model, data, qs[i], dq);
    long before = testing::AllocationCount();
    Linearize(model, data, ws, &lin);
    linearize += testing::AllocationCount() - before;
    before = testing::AllocationCount();
    DiscretizeLinearized(lin, 0.05, ws, &disc);
    discretize += testing::AllocationCount() - before;
  }
  EXPECT_EQ(linearize, 0);
  EXPECT_EQ(discretize, 0);
  EXPECT_TRUE(disc.Ad.allFinite());
}

}  // namespace
}  // namespace softmpc
