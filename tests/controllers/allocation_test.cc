// The hot path allocates nothing after setup (docs/design.md): OCP cost/gradient/Hessian
// evaluation with every term, the DARE on reused sizes with the shipped refinement, and the
// command limiter. Counted with the test tree's malloc counter (tests/common), which sees Eigen's
// malloc as well as operator new; the test first shows that it counts both.
#include <gtest/gtest.h>

#include <Eigen/QR>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "controllers/command_limiter.h"
#include "controllers/factory.h"
#include "controllers/quasi_static_controller.h"
#include "model/dynamics.h"
#include "model/statics.h"
#include "optimal_control/dare.h"
#include "optimal_control/ocp.h"
#include "optimal_control/ocp_terms.h"
#include "tests/common/allocation_counter.h"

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
  // Soft rows (soft_mpc's joint set): q = 0.1 violates the upper rows.
  ocp.constraints.lower = Eigen::VectorXd::Constant(8, -kInfinity);
  ocp.constraints.upper = Eigen::VectorXd::Constant(8, 0.05);
  ocp.constraints.soft_quadratic = Eigen::VectorXd::Constant(8, 2e4);
  ocp.constraints.soft_linear = Eigen::VectorXd::Constant(8, 100);
  for (int r = 0; r < 8; ++r) {
    ocp.constraints.row.push_back(r);
    ocp.constraints.col.push_back(r % 4);
    ocp.constraints.value.push_back(r < 4 ? 1.0 : -1.0);
  }
  ReferencePreview preview;
  preview.points.assign(8, Eigen::Vector3d(0.05, 0.02, -0.26));
  const Eigen::VectorXd z = Eigen::VectorXd::Constant(dims.num_vars(), 0.1);
  Eigen::VectorXd g(dims.num_vars());
  std::vector<double> hv(ocp.hessian_nonzeros());
  ocp.Evaluate(z, &g, hv.data());
  Eigen::VectorXd dz = Eigen::VectorXd::Constant(dims.num_vars(), -0.01);
  double slope = 0;
  ASSERT_GT(ocp.SoftPenalty(z, &dz, &slope), 0.0);
  ocp.MaxViolation(z);

  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(8, 8) * 0.9, B = Eigen::MatrixXd::Ones(8, 4) * 0.1,
                  Q = Eigen::MatrixXd::Identity(8, 8), R = Eigen::MatrixXd::Identity(4, 4), P, K;
  A(0, 1) = 0.1;
  // Every path of the solver: a tolerance below what doubling reaches, so that the shipped 3
  // Newton refinement steps all run (1e3·tolerance still accepts the result), and doubling
  // stopped after one step with no refinement, so that the value-iteration fallback runs.
  DareOptions newton, fallback;
  newton.max_refinement_steps = 3;
  newton.tolerance = 1e-17;
  fallback.max_doubling_iterations = 1;
  fallback.max_refinement_steps = 0;
  DareSolver dare(newton), dare_fallback(fallback);
  dare.Solve(A, B, Q, R, &P, &K);  // warm-up: the buffers reach their sizes
  dare_fallback.Solve(A, B, Q, R, &P, &K);

  CommandLimiter lim(model, 5000, 0);
  Eigen::VectorXd u_prev = Eigen::VectorXd::Zero(4), u = Eigen::VectorXd::Constant(4, 1e5);

  // The counter counts: Eigen (malloc) and operator new.
  long probe = testing::AllocationCount();
  Eigen::VectorXd fresh(64);
  fresh.setZero();
  EXPECT_GT(testing::AllocationCount(), probe);
  probe = testing::AllocationCount();
  auto boxed = std::make_unique<double>(1.0);
  EXPECT_GT(testing::AllocationCount(), probe);

  long ocp_allocations = 0, dare_allocations = 0, limiter_allocations = 0;
  int refinements = 0;
  for (int i = 0; i < 10; ++i) {
    A(0, 1) = 0.1 + 0.01 * i;  // a new problem each time, same sizes
    long before = testing::AllocationCount();
    t->SetReference(preview);
    ocp.Evaluate(z, &g, hv.data());
    ocp.SoftPenalty(z, &dz, &slope);
    ocp.MaxViolation(z);
    ocp_allocations += testing::AllocationCount() - before;
    before = testing::AllocationCount();
    const DareResult r = dare.Solve(A, B, Q, R, &P, &K);
    const DareResult rf = dare_fallback.Solve(A, B, Q, R, &P, &K);
    dare_allocations += testing::AllocationCount() - before;
    EXPECT_EQ(r.status, DareStatus::kConverged);
    refinements += r.iterations;
    EXPECT_EQ(rf.status, DareStatus::kFallbackConverged);
    before = testing::AllocationCount();
    lim.Apply(u_prev, u);
    limiter_allocations += testing::AllocationCount() - before;
  }
  EXPECT_EQ(ocp_allocations, 0) << "OCP evaluation allocated";
  EXPECT_EQ(dare_allocations, 0) << "DARE allocated";
  EXPECT_EQ(limiter_allocations, 0) << "limiter allocated";
  EXPECT_GT(refinements, 10 * 3);  // doubling and the Newton steps ran each time
  (void)*boxed;
}

// QuasiStaticController::Compute allocates nothing after its first step, in both modes: IK, the
// static-pressure solve (its QR of the constant A factored once, in the controller's
// StaticsWorkspace), the limiter. The reference moves every step, the IK iterates and the command
// changes, so the whole step runs; the window starts after the first Compute (the counter is
// shown to count in the test above).
TEST(AllocationTest, QuasiStaticComputeDoesNotAllocateAfterTheFirstStep) {
  const ArmModel model = ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml");
  for (const std::string mode : {"closed_loop", "feedforward"}) {
    SCOPED_TRACE(mode);
    QuasiStaticOptions o = LoadQuasiStaticOptions(
        YAML::LoadFile(SOFTMPC_SOURCE_DIR "/config/controllers/quasi_static.yaml"),
        "quasi_static.yaml");
    o.mode = mode;
    QuasiStaticController c(model, o);
    Observation obs;
    obs.q = Eigen::VectorXd::Zero(model.nq());
    obs.dq = Eigen::VectorXd::Zero(model.nq());
    obs.chamber_pressures = Eigen::VectorXd::Zero(model.num_chambers());
    c.Reset(obs);
    ReferencePreview ref;
    ref.points.assign(1, Eigen::Vector3d(0.05, 0.0, -0.26));
    ArmData data = model.MakeData();
    auto step = [&](int k) -> const Command& {
      const double a = 0.3 * k;
      ref.points[0] = Eigen::Vector3d(0.05 * std::cos(a), 0.05 * std::sin(a), -0.26);
      obs.time_s = k * o.period_s;
      obs.q = 0.9 * obs.q + 0.1 * c.ik_solution();  // the arm follows (no temporaries kept)
      return c.Compute(obs, ref);
    };
    step(0);  // the first step may size what it needs
    long allocations = 0;
    int fallbacks = 0, ik_iterations = 0, command_changes = 0;
    Eigen::VectorXd previous = step(1).pseudo_pressures;
    for (int k = 2; k < 40; ++k) {
      const long before = testing::AllocationCount();
      const Command& cmd = step(k);
      allocations += testing::AllocationCount() - before;
      fallbacks += c.stats().fallback;
      ik_iterations += c.stats().iterations;
      command_changes += !cmd.pseudo_pressures.isApprox(previous, 1e-9);
      previous = cmd.pseudo_pressures;
    }
    EXPECT_EQ(allocations, 0) << "QuasiStaticController::Compute allocated";
    EXPECT_EQ(fallbacks, 0);
    EXPECT_GT(ik_iterations, 38);     // the IK ran every step
    EXPECT_GT(command_changes, 30);   // and moved the command
  }
}

// The lab's controllers (osc with both null-space projectors and a potential field,
// inverse_dynamics, curvature_pid with I and D on): Compute allocates nothing after its first.
TEST(AllocationTest, TheLabControllersComputeDoesNotAllocateAfterTheFirstStep) {
  const ArmModel model = ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"osc", "{obstacles: {centres_m: [[0, 0.1, -0.26]]}}"},
      {"osc", "{null_space: dynamic}"},
      {"inverse_dynamics", "{}"},
      {"curvature_pid", "{ki_pa_per_rad_s: 1.0e+4, kd_pa_s_per_rad: 1.0e+3}"},
  };
  for (const auto& [type, options] : cases) {
    SCOPED_TRACE(type + " " + options);
    std::unique_ptr<Controller> c = MakeController(type, model, YAML::Load(options), "<test>");
    Observation obs;
    obs.q = Eigen::VectorXd::LinSpaced(model.nq(), 0.2, -0.3);
    obs.dq = Eigen::VectorXd::LinSpaced(model.nq(), 0.1, -0.2);
    obs.chamber_pressures = Eigen::VectorXd::Constant(model.num_chambers(), 10e3);
    c->Reset(obs);
    ReferencePreview ref;
    ref.points.assign(c->preview_steps() + 1, Eigen::Vector3d::Zero());
    auto step = [&](int k) -> const Command& {
      for (std::size_t j = 0; j < ref.points.size(); ++j) {
        const double a = 0.05 * (k + static_cast<double>(j));
        ref.points[j] = Eigen::Vector3d(0.08 * std::cos(a), 0.08 * std::sin(a), -0.26);
      }
      obs.q *= 0.99;
      return c->Compute(obs, ref);
    };
    step(0);
    long allocations = 0;
    int fallbacks = 0, changes = 0;
    Eigen::VectorXd previous = step(1).pseudo_pressures;
    for (int k = 2; k < 40; ++k) {
      const long before = testing::AllocationCount();
      const Command& cmd = step(k);
      allocations += testing::AllocationCount() - before;
      fallbacks += c->stats().fallback;
      changes += !cmd.pseudo_pressures.isApprox(previous, 1e-9);
      previous = cmd.pseudo_pressures;
    }
    EXPECT_EQ(allocations, 0) << "Compute allocated";
    EXPECT_EQ(fallbacks, 0);
    EXPECT_GT(changes, 30);  // the law moved the command
  }
}

// The workspace's precomputed operator is the QR least-squares solve it replaces (to round-off:
// the operator applies the same factorisation in another order).
TEST(AllocationTest, StaticsWorkspaceSolveEqualsTheQrSolveWithoutAllocating) {
  const ArmModel model = ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml");
  ArmData data = model.MakeData();
  StaticsWorkspace ws(model);
  Eigen::VectorXd q(model.nq()), u(model.nu()), expected(model.nu()), rhs(model.nq());
  long allocations = 0;
  double worst = 0;
  for (int k = 0; k < 20; ++k) {
    for (int i = 0; i < model.nq(); ++i) q[i] = 0.4 * std::sin(1.3 * k + i);
    const long before = testing::AllocationCount();
    StaticPseudoPressure(model, data, q, u, ws);
    allocations += testing::AllocationCount() - before;
    Dynamics(model, data, q, Eigen::VectorXd::Zero(model.nq()));
    rhs = model.K() * q + data.g;
    expected = model.A().colPivHouseholderQr().solve(rhs);
    worst = std::max(worst, (u - expected).cwiseAbs().maxCoeff() / expected.cwiseAbs().maxCoeff());
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_LT(worst, 1e-12);  // a few ulps of the largest pseudo-pressure
}

}  // namespace
}  // namespace softmpc
