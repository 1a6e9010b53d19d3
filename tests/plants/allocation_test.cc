// Plant Step and Measure (and the estimator) allocate nothing after warm-up: every malloc of
// this binary (Eigen, the standard library, SUNDIALS, Bullet) is counted. BulletPlant is checked
// without contacts (Bullet allocates contact manifolds when they appear).
#include <gtest/gtest.h>

#include "tests/common/allocation_counter.h"

#include <atomic>
#include <cmath>
#include <cstdlib>

#include "plants/bullet_plant.h"
#include "plants/cvode_plant.h"
#include "plants/estimator.h"

namespace softmpc {
namespace {

ArmModel Sopra() { return ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml"); }

void Command(double t, Eigen::VectorXd* p) {
  *p << 25000 + 20000 * std::sin(3 * t), 10000, 0, 0, 20000 + 15000 * std::sin(5 * t), 5000;
}

TEST(PlantAllocation, CvodeStepMeasureAndEstimatorAllocateNothing) {
  CvodePlantOptions o;
  o.sensor.position_noise_m = 1e-4;
  o.sensor.rotation_noise_rad = 1e-3;
  o.sensor.pressure_noise_pa = 50;
  CvodePlant plant(Sopra(), o);
  plant.SetTipForce(Eigen::Vector3d(0.01, 0, 0));
  StateEstimator estimator(plant.model());
  Eigen::VectorXd p(6);
  for (int k = 0; k < 20; ++k) {  // warm-up: buffers reach their working size
    Command(plant.time(), &p);
    ASSERT_EQ(plant.Step(1.0 / 30, p), StepStatus::kOk);
    estimator.Update(plant.Measure());
  }
  const long before = testing::AllocationCount();
  for (int k = 0; k < 60; ++k) {
    Command(plant.time(), &p);
    ASSERT_EQ(plant.Step(1.0 / 30, p), StepStatus::kOk);
    estimator.Update(plant.Measure());
  }
  EXPECT_EQ(testing::AllocationCount() - before, 0);
}

TEST(PlantAllocation, BulletStepAndMeasureAllocateNothingWithoutContacts) {
  BulletPlant plant(Sopra());
  Eigen::VectorXd p(6);
  for (int k = 0; k < 20; ++k) {
    Command(plant.time(), &p);
    ASSERT_EQ(plant.Step(0.01, p), StepStatus::kOk);
    plant.Measure();
  }
  const long before = testing::AllocationCount();
  for (int k = 0; k < 20; ++k) {
    Command(plant.time(), &p);
    ASSERT_EQ(plant.Step(0.01, p), StepStatus::kOk);
    plant.Measure();
  }
  EXPECT_EQ(testing::AllocationCount() - before, 0);
}

}  // namespace
}  // namespace softmpc
