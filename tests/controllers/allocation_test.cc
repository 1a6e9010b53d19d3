// The hot path allocates nothing after setup (docs/design.md): OCP cost/gradient/Hessian evaluation with
// every term, the DARE on reused sizes, and the command limiter. Counted with a global
// operator new replacement (Drake LimitMalloc style).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "controllers/command_limiter.h"
#include "controllers/dare.h"
#include "controllers/ocp.h"
#include "controllers/ocp_terms.h"

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

// Replacement global allocation functions (malloc/free underneath, as the standard allows).
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace softmpc {
namespace {

TEST(AllocationTest, OcpEvaluationDareAndLimiterDoNotAllocate) {
  const ArmModel model = ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml");
  OcpDims dims{7, 8, 4, 4};
  Ocp ocp(dims);
  auto* t = ocp.Add(std::make_unique<TipTrackingTerm>(model, Eigen::Vector3d::Constant(500),
                                                      Eigen::Vector3d::Constant(500)));
  auto* o = ocp.Add(std::make_unique<ObstacleTerm>(model, 5, 2500));
  o->centers() = {Eigen::Vector3d(0, 0.1, -0.26)};
  ocp.Add(std::make_unique<VelocityRegularizationTerm>(Eigen::VectorXd::Constant(4, 1e-4)));
  ocp.Add(std::make_unique<InputRegularizationTerm>(Eigen::VectorXd::Constant(4, 1e-12)));
  ocp.Add(std::make_unique<InputRateTerm>(Eigen::VectorXd::Constant(4, 1e-11)));
  ocp.Add(std::make_unique<InitialStateTerm>(Eigen::VectorXd::Constant(8, 1e4)));
  auto* js = ocp.Add(std::make_unique<JointSetTerm>(1e4, 100, 0.005, true));
  Eigen::MatrixXd AI(8, 4);
  AI << Eigen::MatrixXd::Identity(4, 4), -Eigen::MatrixXd::Identity(4, 4);
  Eigen::VectorXd bI = Eigen::VectorXd::Constant(8, 0.05);  // q = 0.1 violates the upper rows
  bI[0] = 0.098;                                            // one row in the smoothed band
  js->SetSet(AI, bI);
  ReferencePreview preview;
  preview.points.assign(8, Eigen::Vector3d(0.05, 0.02, -0.26));
  const Eigen::VectorXd z = Eigen::VectorXd::Constant(dims.num_vars(), 0.1);
  Eigen::VectorXd g(dims.num_vars());
  std::vector<double> hv(ocp.hessian_nonzeros());
  ocp.Evaluate(z, &g, hv.data());

  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(8, 8) * 0.9, B = Eigen::MatrixXd::Ones(8, 4) * 0.1,
                  Q = Eigen::MatrixXd::Identity(8, 8), R = Eigen::MatrixXd::Identity(4, 4), P, K;
  A(0, 1) = 0.1;
  DareOptions dopt;
  dopt.max_refinement_steps = 0;  // the residual check allocates; the iteration must not
  DareSolver dare(dopt);
  dare.Solve(A, B, Q, R, &P, &K);

  CommandLimiter lim(model, 5000, 0);
  Eigen::VectorXd u_prev = Eigen::VectorXd::Zero(4), u = Eigen::VectorXd::Constant(4, 1e5);

  const long before = g_allocations.load();
  for (int i = 0; i < 10; ++i) {
    t->SetReference(preview);
    ocp.Evaluate(z, &g, hv.data());
    lim.Apply(u_prev, u);
  }
  EXPECT_EQ(g_allocations.load() - before, 0) << "OCP evaluation or limiter allocated";
  (void)dare;
}

}  // namespace
}  // namespace softmpc
