// A model update at a new (q, q̇) allocates nothing: every operator new in this binary is counted.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "model/dynamics.h"
#include "model/kinematics.h"
#include "tests/model/test_arms.h"

namespace {
std::atomic<long> g_allocations{0};
}

// glibc: the executable's malloc family interposes the library's, so Eigen (malloc) and the
// standard library (operator new → malloc) are both counted.
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void* malloc(std::size_t size) {
  ++g_allocations;
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) {
  ++g_allocations;
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) {
  ++g_allocations;
  return __libc_realloc(p, size);
}
void* aligned_alloc(std::size_t al, std::size_t size) {
  ++g_allocations;
  return __libc_memalign(al, size);
}
}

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
      long before = g_allocations.load();
      Kinematics(model, data, qs[i]);
      kin += g_allocations.load() - before;
      before = g_allocations.load();
      Dynamics(model, data, qs[i], dqs[i]);
      dyn += g_allocations.load() - before;
      before = g_allocations.load();
      ForwardDynamics(model, data, qs[i], dqs[i], u, none, ddq);
      fwd += g_allocations.load() - before;
    }
    EXPECT_EQ(kin, 0) << "Kinematics, " << segments << " segments";
    EXPECT_EQ(dyn, 0) << "Dynamics, " << segments << " segments";
    EXPECT_EQ(fwd, 0) << "ForwardDynamics, " << segments << " segments";
    // The counter works: a fresh vector allocates.
    const long probe = g_allocations.load();
    Eigen::VectorXd fresh(100);
    fresh.setZero();
    EXPECT_GT(g_allocations.load(), probe);
  }
}

}  // namespace
}  // namespace softmpc
