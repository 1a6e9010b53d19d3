// A model update at a new (q, q̇) allocates nothing: every operator new in this binary is counted.
#include <gtest/gtest.h>

#include "tests/common/allocation_counter.h"

#include <atomic>
#include <cstdlib>
#include <new>

#include "model/dynamics.h"
#include "model/kinematics.h"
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

}  // namespace
}  // namespace softmpc
