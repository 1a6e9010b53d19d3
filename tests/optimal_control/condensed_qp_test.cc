// Condensed dual active-set QP (optimal_control/condensed_qp.h): on the random stage-wise
// problems of the Riccati tests it agrees with the dense KKT reference on its own active set
// and with the Riccati solver (1e-8, soft rows, free and fixed x_0, exact equalities), recovers
// constructed KKT points, flags hard infeasibility and the iteration cap, a warm-started working
// set gives the same answer in fewer iterations, a repeated Solve allocates nothing, and every
// QP of the shipped closed-loop dumps re-solves to its recorded result (objective 1e-9
// relative, primal 1e-6).
#include "optimal_control/condensed_qp.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <stdexcept>
#include <string>

#include "optimal_control/qp_backend.h"
#include "optimal_control/qp_dump.h"
#include "optimal_control/riccati_qp.h"
#include "optimal_control/sqp_solver.h"
#include "tests/common/allocation_counter.h"
#include "tests/common/stage_qp_fixtures.h"

namespace softmpc {
namespace {

using namespace qp_fixtures;

RiccatiQpOptions TightRiccati() {
  RiccatiQpOptions o;
  o.tolerance = 1e-12;
  return o;
}

// Largest |difference| of the primal (x, u, ξ) and of the dual (π, every multiplier).
void Difference(const RiccatiQpSolution& a, const RiccatiQpSolution& b, double* primal,
                double* dual) {
  *primal = *dual = 0;
  auto dev = [](const Eigen::VectorXd& p, const Eigen::VectorXd& q) {
    return p.size() ? (p - q).lpNorm<Eigen::Infinity>() : 0.0;
  };
  for (size_t k = 0; k < a.x.size(); ++k) {
    *primal =
        std::max({*primal, dev(a.x[k], b.x[k]), dev(a.u[k], b.u[k]), dev(a.slack[k], b.slack[k])});
    if (k + 1 < a.x.size()) *dual = std::max(*dual, dev(a.pi[k], b.pi[k]));
    *dual = std::max({*dual, dev(a.lam_x_lo[k], b.lam_x_lo[k]), dev(a.lam_x_hi[k], b.lam_x_hi[k]),
                      dev(a.lam_u_lo[k], b.lam_u_lo[k]), dev(a.lam_u_hi[k], b.lam_u_hi[k]),
                      dev(a.lam_g_lo[k], b.lam_g_lo[k]), dev(a.lam_g_hi[k], b.lam_g_hi[k])});
  }
}

TEST(CondensedQpTest, MatchesDenseKktAndRiccatiOnRandomProblems) {
  int active = 0, inactive = 0, soft_violated = 0, infeasible = 0;
  for (unsigned seed = 1; seed <= 40; ++seed) {
    Rng rng(seed);
    const int N = rng.Int(3, 10);
    std::vector<int> nx, nu, ng;
    RandomSizes(rng, N, &nx, &nu, &ng);
    StageQp qp = RandomDynamics(rng, nx, nu, ng);
    AddRandomConstraints(rng, &qp, true);
    if (seed % 2 == 0) qp.x_lo[0] = qp.x_hi[0] = rng.Normal(nx[0], 1) * 0.3;  // fixed x_0
    CondensedQpSolver solver;
    RiccatiQpSolver riccati(TightRiccati());
    RiccatiQpSolution sol, ref;
    const QpStatus status = solver.Solve(qp, &sol);
    ASSERT_EQ(status, riccati.Solve(qp, &ref)) << "seed " << seed;
    if (status == QpStatus::kInfeasible) {  // a fixed x_0 the input bounds cannot steer
      ++infeasible;
      continue;
    }
    ASSERT_EQ(status, QpStatus::kSolved) << "seed " << seed;
    // Its own active set (λ > slack: exact zeros on inactive sides) in the dense KKT system.
    const DenseCheck c = CheckAgainstDenseKkt(qp, sol);
    ASSERT_TRUE(c.full_rank) << "seed " << seed;
    EXPECT_LT(c.primal_error, 1e-8) << "seed " << seed;
    EXPECT_LT(c.dual_error, 1e-8) << "seed " << seed;
    EXPECT_LT(sol.res_stationarity, 1e-9) << "seed " << seed;
    EXPECT_LT(sol.res_inequality, 1e-9) << "seed " << seed;
    EXPECT_LT(sol.res_equality, 1e-12) << "seed " << seed;
    EXPECT_LT(sol.mu, 1e-12) << "seed " << seed;
    // The Riccati solver (tight, polished) on the same problem.
    double primal, dual;
    Difference(sol, ref, &primal, &dual);
    EXPECT_LT(primal, 1e-8) << "seed " << seed;
    EXPECT_LT(dual, 1e-8) << "seed " << seed;
    EXPECT_NEAR(sol.objective, ref.objective, 1e-10 * std::max(1.0, std::abs(ref.objective)));
    active += c.active, inactive += c.inactive, soft_violated += c.soft_violated;
  }
  EXPECT_GT(active, 50);
  EXPECT_GT(inactive, 50);
  EXPECT_GT(soft_violated, 10);
  EXPECT_LT(infeasible, 10);
}

TEST(CondensedQpTest, RecoversConstructedKktPoints) {
  for (unsigned seed = 20; seed < 40; ++seed) {
    const ConstructedKkt c = MakeConstructedKkt(seed);
    CondensedQpSolver solver;
    RiccatiQpSolution sol;
    ASSERT_EQ(solver.Solve(c.qp, &sol), QpStatus::kSolved) << seed;
    double primal, dual;
    ConstructedError(c, sol, &primal, &dual);
    EXPECT_LT(primal, 1e-10) << seed;
    EXPECT_LT(dual, 1e-10) << seed;
  }
  // Weakly active bounds (active with multiplier 0): the primal point is still unique.
  for (unsigned seed = 20; seed < 40; ++seed) {
    const ConstructedKkt c = MakeConstructedKkt(seed, true);
    CondensedQpSolver solver;
    RiccatiQpSolution sol;
    ASSERT_EQ(solver.Solve(c.qp, &sol), QpStatus::kSolved) << seed;
    double primal, dual;
    ConstructedError(c, sol, &primal, &dual);
    EXPECT_LT(primal, 1e-10) << seed;
    EXPECT_LT(sol.res_stationarity, 1e-10) << seed;
  }
}

// x_0 fixed, half of x_N fixed, an input fixed and a general equality row: all met exactly, the
// dense KKT solve of the same equalities agrees, with and without other constraints.
TEST(CondensedQpTest, ExactEqualities) {
  for (unsigned seed = 50; seed < 56; ++seed) {
    Rng rng(seed);
    const int N = rng.Int(3, 10);
    std::vector<int> nx, nu, ng;
    RandomSizes(rng, N, &nx, &nu, &ng);
    StageQp qp = RandomDynamics(rng, nx, nu, ng);  // rows present but with no sides
    qp.x_lo[0] = qp.x_hi[0] = rng.Normal(nx[0], 1);
    const int half = std::max(1, nx[N] / 2);
    qp.x_lo[N].head(half) = qp.x_hi[N].head(half) = rng.Normal(half, 1);
    const int mid = N / 2;
    if (nu[mid] > 0) qp.u_lo[mid][0] = qp.u_hi[mid][0] = 0.3;
    CondensedQpSolver solver;
    RiccatiQpSolution sol;
    ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved) << seed;
    EXPECT_LT((sol.x[N].head(half) - qp.x_lo[N].head(half)).lpNorm<Eigen::Infinity>(), 1e-12);
    const DenseCheck c = CheckAgainstDenseKkt(qp, sol);
    ASSERT_TRUE(c.full_rank) << seed;
    EXPECT_EQ(c.active, nx[0] + half + (nu[mid] > 0 ? 1 : 0)) << seed;
    EXPECT_LT(c.primal_error, 1e-9) << seed;
    EXPECT_LT(c.dual_error, 1e-9) << seed;
  }
  StageQp qp = TargetProblem(8, 6, 3, 2, 9);
  const Eigen::VectorXd target = Eigen::VectorXd::LinSpaced(6, -0.2, 0.3);
  qp.x_lo[8] = qp.x_hi[8] = target;
  for (int k = 0; k <= 8; ++k) {
    qp.soft_quadratic[k].setZero();
    qp.soft_linear[k].setZero();
    qp.g_lo[k].setConstant(-kInf);
    qp.g_hi[k].setConstant(kInf);
  }
  qp.g_lo[3][0] = qp.g_hi[3][0] = 0.05;
  for (int k = 0; k < 8; ++k) {
    qp.u_lo[k].setConstant(-10);
    qp.u_hi[k].setConstant(10);
  }
  CondensedQpSolver solver;
  RiccatiQpSolution sol, ref;
  ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved);
  EXPECT_LT((sol.x[8] - target).lpNorm<Eigen::Infinity>(), 1e-12);
  EXPECT_NEAR((qp.C[3].row(0) * sol.x[3] + qp.D[3].row(0) * sol.u[3]).value(), 0.05, 1e-12);
  RiccatiQpSolver riccati(TightRiccati());
  ASSERT_EQ(riccati.Solve(qp, &ref), QpStatus::kSolved);
  double primal, dual;
  Difference(sol, ref, &primal, &dual);
  EXPECT_LT(primal, 1e-8);
  EXPECT_LT(dual, 1e-8);
}

TEST(CondensedQpTest, InfeasibleHardAndAnalyticSoftSlack) {
  CondensedQpSolver solver;
  RiccatiQpSolution sol;
  EXPECT_EQ(solver.Solve(OneDimensional(false), &sol), QpStatus::kInfeasible);
  StageQp xb = OneDimensional(false);
  xb.g_lo[1].setConstant(-kInf);
  xb.x_lo[1].setConstant(1.5);
  EXPECT_EQ(solver.Solve(xb, &sol), QpStatus::kInfeasible);
  Rng rng(7);
  std::vector<int> nx, nu, ng;
  RandomSizes(rng, 5, &nx, &nu, &ng);
  StageQp big = RandomDynamics(rng, nx, nu, ng);
  AddRandomConstraints(rng, &big, false);
  big.x_lo[0] = big.x_hi[0] = Eigen::VectorXd::Zero(nx[0]);
  big.x_lo[5][0] = 1e3;
  EXPECT_EQ(solver.Solve(big, &sol), QpStatus::kInfeasible) << sol.iterations;
  // Inconsistent equalities: x_1 = 0.5 as a bound and x_1 = 0.7 as a general row.
  StageQp eq = OneDimensional(false);
  eq.g_lo[1].setConstant(0.7);
  eq.g_hi[1].setConstant(0.7);
  eq.x_lo[1].setConstant(0.5);
  eq.x_hi[1].setConstant(0.5);
  EXPECT_EQ(solver.Solve(eq, &sol), QpStatus::kInfeasible);
  // Soft (see riccati_qp_test): u = 1, ξ = 0.5, λ_g = 6, λ_u,hi = 5.
  ASSERT_EQ(solver.Solve(OneDimensional(true), &sol), QpStatus::kSolved);
  EXPECT_NEAR(sol.u[0][0], 1, 1e-14);
  EXPECT_NEAR(sol.slack[1][0], 0.5, 1e-14);
  EXPECT_NEAR(sol.lam_g_lo[1][0], 6, 1e-13);
  EXPECT_NEAR(sol.lam_u_hi[0][0], 5, 1e-13);
  EXPECT_NEAR(sol.objective, 0.5 + 0.5 * 10 * 0.25 + 0.5, 1e-14);
  // The same soft row with a purely linear penalty z = 10: λ_g = z, ξ = 0.5.
  StageQp linear = OneDimensional(true);
  linear.soft_quadratic[1].setZero();
  linear.soft_linear[1].setConstant(10);
  ASSERT_EQ(solver.Solve(linear, &sol), QpStatus::kSolved);
  EXPECT_NEAR(sol.slack[1][0], 0.5, 1e-9);
  EXPECT_NEAR(sol.u[0][0], 1, 1e-9);
}

TEST(CondensedQpTest, RespectsIterationCapAndFailsOnNaN) {
  StageQp qp = TargetProblem(7, 8, 4, 4, 3);
  CondensedQpOptions o;
  o.max_iterations = 2;
  o.warm_start = false;
  CondensedQpSolver solver(o);
  RiccatiQpSolution sol;
  EXPECT_EQ(solver.Solve(qp, &sol), QpStatus::kIterationLimit);
  EXPECT_EQ(sol.iterations, 3);  // the first equality QP and 2 working-set changes
  solver.mutable_options().max_iterations = 500;
  EXPECT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved);
  EXPECT_GT(sol.iterations, 3);
  qp.q[2][1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(solver.Solve(qp, &sol), QpStatus::kNumericalFailure);
  qp.q[2][1] = 0;
  qp.A[1](0, 0) = kInf;
  EXPECT_EQ(solver.Solve(qp, &sol), QpStatus::kNumericalFailure);
}

// A sequence of nearby problems (the gradient and x_0 perturbed, as between MPC steps): the
// warm-started working set gives the cold answer in fewer working-set changes.
TEST(CondensedQpTest, WarmStartSameAnswerFewerIterations) {
  int warm_total = 0, cold_total = 0;
  for (unsigned seed : {4u, 5u, 6u}) {
    StageQp qp = TargetProblem(10, 8, 4, 4, seed);
    CondensedQpOptions co;
    co.warm_start = false;
    CondensedQpSolver cold(co), warm;
    RiccatiQpSolution cs, ws;
    ASSERT_EQ(warm.Solve(qp, &ws), QpStatus::kSolved);
    Rng rng(seed + 100);
    for (int step = 0; step < 5; ++step) {
      for (int k = 0; k <= qp.horizon; ++k) qp.q[k] += 0.02 * rng.Normal(qp.nx[k], 1);
      qp.x_lo[0] = qp.x_hi[0] = qp.x_lo[0] + 0.02 * rng.Normal(qp.nx[0], 1);
      ASSERT_EQ(cold.Solve(qp, &cs), QpStatus::kSolved);
      ASSERT_EQ(warm.Solve(qp, &ws), QpStatus::kSolved);
      double primal, dual;
      Difference(ws, cs, &primal, &dual);
      EXPECT_LT(primal, 1e-10) << seed << " step " << step;
      EXPECT_LT(dual, 1e-9) << seed << " step " << step;
      EXPECT_LE(ws.iterations, cs.iterations) << seed << " step " << step;
      // Even a working set that is right from the start counts one iteration (its equality QP):
      // the MPC takes 0 iterations for "the solver did not move" (a capped SQP is then no plan).
      EXPECT_GE(ws.iterations, 1);
      warm_total += ws.iterations, cold_total += cs.iterations;
    }
  }
  std::printf("working-set changes over 15 solves: warm %d, cold %d\n", warm_total, cold_total);
  EXPECT_LT(2 * warm_total, cold_total);
}

TEST(CondensedQpTest, SecondSolveDoesNotAllocate) {
  StageQp qp = TargetProblem(7, 16, 4, 6, 11);
  CondensedQpSolver solver;
  RiccatiQpSolution sol;
  ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved);
  qp.q[3] *= 1.1;  // new data, same sizes and pattern; warm start on (default)
  qp.x_lo[0] = qp.x_hi[0] = qp.x_lo[0] * 0.9;
  qp.x_hi[4][5] = 0.1;  // a bound appears: same sizes
  const long before = testing::AllocationCount();
  const QpStatus status = solver.Solve(qp, &sol);
  EXPECT_EQ(testing::AllocationCount() - before, 0);
  EXPECT_EQ(status, QpStatus::kSolved);
  CondensedQpOptions cold;
  cold.warm_start = false;
  solver.mutable_options() = cold;
  const long before_cold = testing::AllocationCount();
  EXPECT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved);
  EXPECT_EQ(testing::AllocationCount() - before_cold, 0);
}

// solver.qp's back-end: auto takes the condensed solver on robust_mpc's N = 7 QPs and the
// Riccati one on pressure_mpc's N = 50 (the crossover of docs/solver.md); each back-end's
// result is its solver's; an unknown name is refused naming it.
TEST(QpBackendTest, AutoPicksByCondensedSizeAndForwards) {
  const QpDump robust = ReadQpDump(SOFTMPC_SOURCE_DIR "/benchmarks/data/qp_robust_n7_circle.dump");
  const QpDump pressure =
      ReadQpDump(SOFTMPC_SOURCE_DIR "/benchmarks/data/qp_pressure_n50_circle.dump");
  const StageQp& small = robust.records[5].qp;
  const StageQp& large = pressure.records[5].qp;
  EXPECT_LE(CondensedVariables(small), kAutoCondensedMaxVariables);
  EXPECT_GT(CondensedVariables(large), kAutoCondensedMaxVariables);
  RiccatiQpSolution s, direct;
  StageQpSolver automatic("auto", robust.options);
  automatic.Setup(small, &s);
  ASSERT_EQ(automatic.Solve(small, &s), QpStatus::kSolved);
  EXPECT_TRUE(automatic.uses_condensed());
  CondensedQpSolver condensed;
  ASSERT_EQ(condensed.Solve(small, &direct), QpStatus::kSolved);
  EXPECT_EQ(s.objective, direct.objective);
  EXPECT_EQ(s.iterations, direct.iterations);
  automatic.Setup(large, &s);
  ASSERT_EQ(automatic.Solve(large, &s), QpStatus::kSolved);
  EXPECT_FALSE(automatic.uses_condensed());
  RiccatiQpSolver interior_point(robust.options);  // the back-end's options
  RiccatiQpSolution riccati_direct;
  interior_point.Setup(large, &riccati_direct);  // as the back-end: from the zero guess
  ASSERT_EQ(interior_point.Solve(large, &riccati_direct), QpStatus::kSolved);
  EXPECT_EQ(s.objective, riccati_direct.objective);
  EXPECT_EQ(s.iterations, riccati_direct.iterations);  // interior-point iterations
  EXPECT_GT(s.iterations, 1);
  // The choice counts the soft rows' slacks and the fixed x_0, which the SQP fills in only after
  // Setup (it sets up on the freshly sized QP: every bound ±∞, every row hard): 80 inputs fit,
  // with 4 soft rows per stage (84 slacks) the condensed QP does not.
  const StageQp soft = TargetProblem(20, 8, 4, 8, 17);
  EXPECT_EQ(CondensedVariables(soft), 80 + 84);
  StageQp blank;
  blank.Resize(soft.nx, soft.nu, soft.ng);
  StageQpSolver sqp_like("auto", RiccatiQpOptions{});
  sqp_like.Setup(blank, &s);
  ASSERT_EQ(sqp_like.Solve(soft, &s), QpStatus::kSolved);
  EXPECT_FALSE(sqp_like.uses_condensed());
  StageQpSolver riccati("riccati", robust.options), forced("condensed", robust.options);
  riccati.Setup(small, &s);
  forced.Setup(large, &direct);
  EXPECT_FALSE(riccati.uses_condensed());
  EXPECT_TRUE(forced.uses_condensed());
  try {
    StageQpSolver bad("osqp", robust.options);
    ADD_FAILURE() << "osqp accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'osqp'"), std::string::npos) << e.what();
  }
  SqpOptions o;
  o.qp_backend = "dense";
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("solver.qp"), std::string::npos) << why;
}

// Every QP of the shipped closed-loop dumps against its recorded (Riccati, polished) result.
class CondensedShippedDumpTest : public ::testing::TestWithParam<const char*> {};

TEST_P(CondensedShippedDumpTest, EveryQpSolvesToTheRecordedResult) {
  const QpDump dump =
      ReadQpDump(std::string(SOFTMPC_SOURCE_DIR "/benchmarks/data/qp_") + GetParam() + ".dump");
  ASSERT_FALSE(dump.records.empty());
  CondensedQpSolver solver;
  RiccatiQpSolution s;
  double worst_objective = 0, worst_primal = 0;
  int iterations_max = 0;
  int unpolished = 0;
  for (const QpRecord& r : dump.records) {
    ASSERT_EQ(r.status, QpStatus::kSolved);
    EXPECT_EQ(solver.Solve(r.qp, &s), QpStatus::kSolved) << "QP " << r.index;
    iterations_max = std::max(iterations_max, s.iterations);
    if (!r.polished) {
      // The recorded point is the interior point's last iterate (its polish was rejected), up
      // to ~1e-7 above the optimum: ours must be no worse and exact on its own active set.
      ++unpolished;
      EXPECT_LE(s.objective, r.objective + 1e-12 * std::max(1.0, std::abs(r.objective)))
          << "QP " << r.index;
      const DenseCheck c = CheckAgainstDenseKkt(r.qp, s);
      EXPECT_TRUE(c.full_rank) << "QP " << r.index;
      EXPECT_LT(c.primal_error, 1e-8) << "QP " << r.index;
      EXPECT_LT(c.dual_error, 1e-8) << "QP " << r.index;
      EXPECT_LT(s.res_inequality, 1e-9) << "QP " << r.index;
      continue;
    }
    const QpAgreement a = CompareQp(r, s);
    worst_objective = std::max(worst_objective, a.objective_rel);
    worst_primal = std::max(worst_primal, a.primal_abs);
    EXPECT_LE(a.objective_rel, 1e-9) << "QP " << r.index;
    EXPECT_LE(a.primal_abs, 1e-6) << "QP " << r.index;
  }
  std::printf("%s: %zu QPs (%d unpolished), objective rel %.2e, primal %.2e, iterations max %d\n",
              GetParam(), dump.records.size(), unpolished, worst_objective, worst_primal,
              iterations_max);
}

INSTANTIATE_TEST_SUITE_P(Shipped, CondensedShippedDumpTest,
                         ::testing::Values("robust_n7_circle", "robust_n7_square",
                                           "pressure_n50_circle"));

}  // namespace
}  // namespace softmpc
