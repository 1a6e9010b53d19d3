// Riccati interior-point QP: against a dense KKT solve on the active set it reports, against
// problems with a constructed KKT point, the unconstrained LQ answer, infeasibility (hard) vs
// the analytic soft slack, the iteration cap, warm start, equality rows, zero allocations in a
// repeated Solve and a NaN datum. Timings are printed, not asserted.
#include "optimal_control/riccati_qp.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <ctime>
#include <iostream>
#include <limits>
#include <random>

#include "tests/common/allocation_counter.h"
#include "tests/common/stage_qp_fixtures.h"

namespace softmpc {
namespace {

using namespace qp_fixtures;

bool AllFiniteStages(const std::vector<Eigen::VectorXd>& v) {
  for (const auto& e : v)
    if (!e.allFinite()) return false;
  return true;
}

// The iterate at duality measure μ is O(μ / min(λ, s)) away from the exact solution; the
// comparisons at 1e-8 need μ well below that.
RiccatiQpOptions Tight() {
  RiccatiQpOptions o;
  o.tolerance = 1e-12;
  return o;
}

TEST(RiccatiQpTest, MatchesDenseKktOnReportedActiveSet) {
  int active = 0, inactive = 0, soft_violated = 0;
  for (unsigned seed = 1; seed <= 12; ++seed) {
    Rng rng(seed);
    const int N = rng.Int(3, 10);
    std::vector<int> nx, nu, ng;
    RandomSizes(rng, N, &nx, &nu, &ng);
    StageQp qp = RandomDynamics(rng, nx, nu, ng);
    AddRandomConstraints(rng, &qp, true);
    RiccatiQpSolver solver(Tight());
    RiccatiQpSolution sol;
    ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved) << "seed " << seed;
    const DenseCheck c = CheckAgainstDenseKkt(qp, sol);
    ASSERT_TRUE(c.full_rank) << "seed " << seed;
    EXPECT_LT(c.primal_error, 1e-8) << "seed " << seed << " strictness " << c.strictness
                                    << " rcond " << c.rcond;
    EXPECT_LT(c.dual_error, 1e-8) << "seed " << seed;
    active += c.active, inactive += c.inactive, soft_violated += c.soft_violated;
  }
  // The seeds exercise all three kinds of rows.
  EXPECT_GT(active, 20);
  EXPECT_GT(inactive, 20);
  EXPECT_GT(soft_violated, 5);
}

// The same comparison at the default tolerance with the polish, on more seeds and at 1e-10: the
// polished point against the dense solution on the active set of a tight unpolished solve (a
// polished point may have sides with λ = slack = 0, which the λ > slack rule cannot place).
// A rejected polish (a near-degenerate row whose guess fails the checks) is allowed on a few
// seeds; its result must then be the IPM's.
TEST(RiccatiQpTest, PolishedMatchesDenseKktOnMoreSeeds) {
  int polished = 0;
  double worst = 0;
  for (unsigned seed = 1; seed <= 40; ++seed) {
    Rng rng(seed);
    const int N = rng.Int(3, 10);
    std::vector<int> nx, nu, ng;
    RandomSizes(rng, N, &nx, &nu, &ng);
    StageQp qp = RandomDynamics(rng, nx, nu, ng);
    AddRandomConstraints(rng, &qp, true);
    RiccatiQpSolver solver;  // default tolerance 1e-9, polish on
    RiccatiQpSolution sol, tight;
    ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved) << "seed " << seed;
    RiccatiQpOptions o = Tight();
    o.polish = false;
    RiccatiQpSolver ipm(o);
    ASSERT_EQ(ipm.Solve(qp, &tight), QpStatus::kSolved) << "seed " << seed;
    const DenseCheck reference = CheckAgainstDenseKkt(qp, tight);
    ASSERT_TRUE(reference.full_rank) << "seed " << seed;
    if (!sol.polished) {
      std::cout << "seed " << seed << ": polish rejected (strictness " << reference.strictness
                << ")\n";
      continue;
    }
    ++polished;
    const DenseCheck c = CheckAgainstDenseKkt(qp, tight, &sol);
    EXPECT_LT(c.primal_error, 1e-10) << "seed " << seed << " strictness " << c.strictness;
    EXPECT_LT(sol.res_stationarity, 1e-12) << "seed " << seed;
    EXPECT_LT(sol.res_inequality, 1e-12) << "seed " << seed;
    EXPECT_LT(sol.mu, 1e-14) << "seed " << seed;
    EXPECT_LT(c.dual_error, 1e-10) << "seed " << seed;
    worst = std::max({worst, c.primal_error, c.dual_error});
  }
  std::cout << "dense KKT, 40 seeds, tolerance 1e-9: " << polished << " polished, worst error "
            << worst << "\n";
  EXPECT_GE(polished, 36);
}


TEST(RiccatiQpTest, RecoversConstructedKktPoint) {
  for (unsigned seed = 20; seed < 30; ++seed) {
    const ConstructedKkt c = MakeConstructedKkt(seed);
    RiccatiQpOptions o = Tight();
    o.polish = false;  // the IPM's own accuracy
    RiccatiQpSolver solver(o);
    RiccatiQpSolution sol;
    ASSERT_EQ(solver.Solve(c.qp, &sol), QpStatus::kSolved) << "seed " << seed;
    EXPECT_FALSE(sol.polished);
    double primal, dual;
    ConstructedError(c, sol, &primal, &dual);
    EXPECT_LT(primal, 1e-8) << seed;
    EXPECT_LT(dual, 1e-8) << seed;
  }
}

// The polish at the default tolerance (1e-9, μ ~ 1e-9): the IPM alone is ~1e-7 off; the
// polished point is the exact solution up to rounding.
TEST(RiccatiQpTest, PolishRecoversConstructedKktPointExactly) {
  double worst_ipm = 0, worst_polished = 0;
  for (unsigned seed = 20; seed < 40; ++seed) {
    const ConstructedKkt c = MakeConstructedKkt(seed);
    RiccatiQpOptions o;
    o.polish = false;
    RiccatiQpSolver ipm(o);
    RiccatiQpSolver polished;  // defaults: polish on
    RiccatiQpSolution a, b;
    ASSERT_EQ(ipm.Solve(c.qp, &a), QpStatus::kSolved) << seed;
    ASSERT_EQ(polished.Solve(c.qp, &b), QpStatus::kSolved) << seed;
    EXPECT_TRUE(b.polished) << seed;
    EXPECT_EQ(b.iterations, a.iterations);
    double primal, dual;
    ConstructedError(c, a, &primal, &dual);
    worst_ipm = std::max({worst_ipm, primal, dual});
    ConstructedError(c, b, &primal, &dual);
    worst_polished = std::max({worst_polished, primal, dual});
    EXPECT_LT(primal, 1e-11) << seed;
    EXPECT_LT(dual, 1e-11) << seed;
    EXPECT_LT(b.res_stationarity, 1e-12) << seed;
    EXPECT_LT(b.res_equality, 1e-12) << seed;
    EXPECT_LT(b.res_inequality, 1e-12) << seed;
    EXPECT_LT(b.mu, 1e-14) << seed;
    EXPECT_LE(b.objective, a.objective + 1e-12 * std::max(1.0, std::abs(a.objective))) << seed;
  }
  std::cout << "constructed KKT points, tolerance 1e-9: IPM error " << worst_ipm
            << ", polished " << worst_polished << "\n";
}

// The small-μ warm start (RiccatiQpOptions::warm_initial_point kSmallMu, the default) from a
// poor guess: x = u = 0 on the constructed problems (Setup sizes the solution with zeros, so
// the Solve is a warm start from the origin). There λ = 10⁻³ / s is far below the active
// sides' multipliers and that start crawls (steps of 10⁻³–10⁻², 10–21 iterations), while the
// cold point solves every seed in fewer than 10. Under a cap of 12 iterations the start alone
// (warm_fallback off) ends in kIterationLimit on most seeds; with the restart from the cold
// point (the default; the restart has its own max_iterations) every seed must be solved, to
// the constructed point, after at most warm_probe_iterations wasted iterations.
TEST(RiccatiQpTest, SmallMuWarmStartRestartsColdWhenItStalls) {
  int stalled = 0, restarted = 0;
  double worst = 0;
  for (unsigned seed = 20; seed < 40; ++seed) {
    const ConstructedKkt c = MakeConstructedKkt(seed);
    RiccatiQpOptions capped;
    capped.max_iterations = 12;
    RiccatiQpOptions alone_options = capped, cold_options = capped;
    alone_options.warm_fallback = false;
    cold_options.warm_initial_point = RiccatiQpOptions::InitialPoint::kCold;
    RiccatiQpSolver alone(alone_options), solver(capped), cold(cold_options);
    RiccatiQpSolution a, b, r;
    alone.Setup(c.qp, &a);
    solver.Setup(c.qp, &b);
    cold.Setup(c.qp, &r);
    const QpStatus status_alone = alone.Solve(c.qp, &a);
    EXPECT_FALSE(a.restarted);
    stalled += status_alone != QpStatus::kSolved;
    ASSERT_EQ(cold.Solve(c.qp, &r), QpStatus::kSolved) << seed;
    ASSERT_EQ(solver.Solve(c.qp, &b), QpStatus::kSolved) << seed;
    restarted += b.restarted;
    if (status_alone != QpStatus::kSolved) {
      EXPECT_TRUE(b.restarted) << seed;
    }
    if (b.restarted) {
      EXPECT_LE(b.iterations, r.iterations + RiccatiQpOptions{}.warm_probe_iterations) << seed;
    } else {
      EXPECT_EQ(b.iterations, a.iterations) << seed;
    }
    EXPECT_TRUE(b.polished) << seed;
    double primal, dual;
    ConstructedError(c, b, &primal, &dual);
    EXPECT_LT(primal, 1e-11) << seed << " restarted " << b.restarted;
    EXPECT_LT(dual, 1e-11) << seed << " restarted " << b.restarted;
    worst = std::max({worst, primal, dual});
  }
  std::cout << "small-mu start from the origin, 12 iterations: " << stalled
            << " of 20 not solved alone, " << restarted << " restarted, worst error " << worst
            << "\n";
  EXPECT_GE(stalled, 1);  // the seeds include a stall of the start alone
  EXPECT_GE(restarted, stalled);
}

// A weakly active bound (active, multiplier 0) on every stage: whichever way the guess goes
// (active with λ ≈ 0, or inactive with slack ≈ 0), the result must be the constructed point;
// an accepted polish to rounding, a rejected one to the IPM's accuracy (O(√μ) on such rows).
TEST(RiccatiQpTest, PolishIsSafeOnDegenerateActiveSet) {
  int accepted = 0;
  for (unsigned seed = 20; seed < 40; ++seed) {
    const ConstructedKkt c = MakeConstructedKkt(seed, true);
    RiccatiQpSolver solver;
    RiccatiQpSolution sol;
    ASSERT_EQ(solver.Solve(c.qp, &sol), QpStatus::kSolved) << seed;
    double primal, dual;
    ConstructedError(c, sol, &primal, &dual);
    // Multipliers need not be unique here (the IPM's differ from the constructed ones by up to
    // ~1e-2), so the duals are checked through the residuals of the polished point.
    EXPECT_LT(primal, sol.polished ? 1e-10 : 1e-3) << seed << " polished " << sol.polished;
    if (sol.polished) {
      EXPECT_LT(sol.res_stationarity, 1e-12) << seed;
      EXPECT_LT(sol.res_inequality, 1e-12) << seed;
      EXPECT_LT(sol.mu, 1e-14) << seed;
    }
    accepted += sol.polished;
  }
  std::cout << "degenerate: polish accepted on " << accepted << " of 20\n";
  EXPECT_GT(accepted, 10);
}

// A loose tolerance leaves a poor active-set guess: the polish must then be rejected (the
// result bit-equal to the unpolished IPM's) or, when accepted, be the exact solution.
TEST(RiccatiQpTest, PolishFromLooseIterateIsExactOrRejected) {
  int accepted = 0, rejected = 0;
  for (unsigned seed = 1; seed <= 40; ++seed) {
    for (bool degenerate : {false, true}) {
      const ConstructedKkt c = MakeConstructedKkt(seed + 100, degenerate);
      RiccatiQpOptions o;
      o.tolerance = 1e-2;
      o.polish = false;
      RiccatiQpSolver ipm(o);
      o.polish = true;
      RiccatiQpSolver polished(o);
      RiccatiQpSolution a, b;
      ASSERT_EQ(ipm.Solve(c.qp, &a), QpStatus::kSolved) << seed;
      ASSERT_EQ(polished.Solve(c.qp, &b), QpStatus::kSolved) << seed;
      if (b.polished) {
        ++accepted;
        double primal, dual;
        ConstructedError(c, b, &primal, &dual);
        EXPECT_LT(primal, 1e-10) << seed << " degenerate " << degenerate;
        if (!degenerate) {
          EXPECT_LT(dual, 1e-10) << seed;  // unique multipliers
        }
        EXPECT_LT(b.res_stationarity, 1e-10) << seed;
      } else {
        ++rejected;
        for (int k = 0; k <= c.qp.horizon; ++k) {
          EXPECT_EQ(a.x[k], b.x[k]) << seed;
          EXPECT_EQ(a.u[k], b.u[k]) << seed;
          EXPECT_EQ(a.lam_g_lo[k], b.lam_g_lo[k]) << seed;
          EXPECT_EQ(a.slack[k], b.slack[k]) << seed;
        }
        EXPECT_EQ(a.objective, b.objective);
        EXPECT_EQ(a.mu, b.mu);
      }
    }
  }
  std::cout << "tolerance 1e-2: polish accepted " << accepted << ", rejected " << rejected
            << "\n";
  EXPECT_GT(rejected, 0);  // the rejection path is exercised
}

TEST(RiccatiQpTest, UnconstrainedEqualsDenseLq) {
  for (unsigned seed = 40; seed < 44; ++seed) {
    Rng rng(seed);
    const int N = rng.Int(3, 10);
    std::vector<int> nx, nu, ng;
    RandomSizes(rng, N, &nx, &nu, &ng);
    StageQp qp = RandomDynamics(rng, nx, nu, ng);  // rows present but with no sides
    for (bool fixed_x0 : {false, true}) {
      if (fixed_x0) qp.x_lo[0] = qp.x_hi[0] = rng.Normal(nx[0], 1);
      RiccatiQpSolver solver(Tight());
      RiccatiQpSolution sol;
      ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved);
      if (!fixed_x0) {
        EXPECT_EQ(sol.iterations, 1);  // one Newton step on an LQ problem
      }
      const DenseCheck c = CheckAgainstDenseKkt(qp, sol);
      ASSERT_TRUE(c.full_rank);
      EXPECT_EQ(c.active, fixed_x0 ? nx[0] : 0);
      EXPECT_LT(c.primal_error, 1e-9) << seed;
      EXPECT_LT(c.dual_error, 1e-9) << seed;
    }
  }
}

// Fixed components (lo = hi) are equalities solved exactly with their own multipliers, not two
// barrier sides: an LQ problem with x_0, half of x_N and one input of the middle stage fixed is
// still one Newton step, and the dense KKT solve of the same equalities agrees.
TEST(RiccatiQpTest, FixedComponentsAreExactEqualities) {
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
    RiccatiQpSolver solver(Tight());
    RiccatiQpSolution sol;
    ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved) << seed;
    EXPECT_EQ(sol.iterations, 1) << seed;
    EXPECT_LT((sol.x[N].head(half) - qp.x_lo[N].head(half)).lpNorm<Eigen::Infinity>(), 1e-12);
    const DenseCheck c = CheckAgainstDenseKkt(qp, sol);
    ASSERT_TRUE(c.full_rank) << seed;
    EXPECT_EQ(c.active, nx[0] + half + (nu[mid] > 0 ? 1 : 0)) << seed;
    EXPECT_LT(c.primal_error, 1e-9) << seed;
    EXPECT_LT(c.dual_error, 1e-9) << seed;
  }
}


// A polish whose guess has no active side (every bound and row inactive, a fixed part of x_N)
// refines with the IPM's last factorisation (RiccatiQpOptions::polish_reuse_factorization):
// the same point as the polish with its own factorisation, exact against the dense KKT system
// (every multiplier 0 but the fixed components'), and closer to it than the IPM's iterate. The
// bounds and rows sit 0.02–0.1 from the unconstrained solution, so that the IPM's barrier terms
// are large enough that the reused factorisation needs more than one refinement step.
TEST(RiccatiQpTest, PolishWithoutActiveSideReusesTheFactorisation) {
  for (unsigned seed = 90; seed < 98; ++seed) {
    Rng rng(seed);
    const int N = rng.Int(3, 10);
    std::vector<int> nx, nu, ng;
    RandomSizes(rng, N, &nx, &nu, &ng);
    StageQp qp = RandomDynamics(rng, nx, nu, ng);
    const int fix = std::max(1, nx[N] / 2);
    qp.x_lo[N].head(fix) = qp.x_hi[N].head(fix) = 0.1 * rng.Normal(fix, 1);
    RiccatiQpSolution free;
    ASSERT_EQ(RiccatiQpSolver(Tight()).Solve(qp, &free), QpStatus::kSolved) << seed;
    for (int k = 0; k <= N; ++k) {
      auto margin = [&](int n) { return Eigen::VectorXd(rng.Normal(n, 1).cwiseAbs() * 0.02 +
                                                        Eigen::VectorXd::Constant(n, 0.02)); };
      const int keep = k == N ? fix : 0;  // the fixed part of x_N stays fixed
      const int nfree = nx[k] - keep;
      qp.x_lo[k].tail(nfree) = free.x[k].tail(nfree) - margin(nfree);
      qp.x_hi[k].tail(nfree) = free.x[k].tail(nfree) + margin(nfree);
      qp.u_lo[k] = free.u[k] - margin(nu[k]);
      qp.u_hi[k] = free.u[k] + margin(nu[k]);
      const Eigen::VectorXd g = qp.C[k] * free.x[k] + qp.D[k] * free.u[k];
      qp.g_lo[k] = g - margin(ng[k]);
      qp.g_hi[k] = g + margin(ng[k]);
      for (int j = 0; j < ng[k]; ++j)
        if (j % 2 == 0) qp.soft_quadratic[k][j] = 10, qp.soft_linear[k][j] = 1;
    }
    RiccatiQpOptions reuse, refactor = reuse, ipm = reuse;
    refactor.polish_reuse_factorization = false;
    ipm.polish = false;
    RiccatiQpSolution a, b, c;
    ASSERT_EQ(RiccatiQpSolver(reuse).Solve(qp, &a), QpStatus::kSolved) << seed;
    ASSERT_EQ(RiccatiQpSolver(refactor).Solve(qp, &b), QpStatus::kSolved) << seed;
    ASSERT_EQ(RiccatiQpSolver(ipm).Solve(qp, &c), QpStatus::kSolved) << seed;
    EXPECT_TRUE(a.polished) << seed;
    EXPECT_TRUE(b.polished) << seed;
    double diff = 0, ipm_diff = 0;
    for (int k = 0; k <= N; ++k) {
      diff = std::max({diff, (a.x[k] - b.x[k]).lpNorm<Eigen::Infinity>(),
                       (a.u[k] - b.u[k]).lpNorm<Eigen::Infinity>()});
      ipm_diff = std::max({ipm_diff, (c.x[k] - b.x[k]).lpNorm<Eigen::Infinity>(),
                           (c.u[k] - b.u[k]).lpNorm<Eigen::Infinity>()});
      auto norm = [](const Eigen::VectorXd& v) { return v.size() ? v.cwiseAbs().maxCoeff() : 0.0; };
      EXPECT_EQ(std::max({norm(a.lam_g_lo[k]), norm(a.lam_g_hi[k]), norm(a.lam_u_lo[k]),
                          norm(a.lam_u_hi[k])}),
                0.0)
          << seed << " stage " << k;
      if (k < N) {
        EXPECT_EQ(std::max(norm(a.lam_x_lo[k]), norm(a.lam_x_hi[k])), 0.0)
            << seed << " stage " << k;
      }
    }
    EXPECT_LT(diff, 1e-12) << seed;
    EXPECT_GT(ipm_diff, 10 * diff) << seed;  // the polish did move the IPM's iterate
    EXPECT_LT((a.x[N].head(fix) - qp.x_lo[N].head(fix)).lpNorm<Eigen::Infinity>(), 1e-12);
    const DenseCheck check = CheckAgainstDenseKkt(qp, a);
    ASSERT_TRUE(check.full_rank) << seed;
    EXPECT_EQ(check.active, fix) << seed;
    EXPECT_LT(check.primal_error, 1e-10) << seed;
    EXPECT_LT(check.dual_error, 1e-10) << seed;
  }
}

// The MPC's stage structure, which the factorisation skips: rows of A_k that are zero (delayed
// inputs), rows of B_k that are zero or a selection, columns of C_k that are zero; with
// constraints and fixed terminal components (the Schur complement). The solution is the dense
// KKT system's on its active set, as on dense stages.
TEST(RiccatiQpTest, StructuralZerosMatchDenseKkt) {
  int zero_rows_a = 0, zero_rows_b = 0, zero_cols_c = 0, active = 0;
  for (unsigned seed = 60; seed < 73; ++seed) {
    // Seed 64's hard rows cannot be met with its fixed x_N: infeasible (so reported, by the
    // solver before the structural kernels too).
    if (seed == 64) continue;
    Rng rng(seed);
    const int N = rng.Int(3, 10);
    std::vector<int> nx, nu, ng;
    RandomSizes(rng, N, &nx, &nu, &ng);
    StageQp qp = RandomDynamics(rng, nx, nu, ng);
    for (int k = 0; k < N; ++k) {
      for (int r = 0; r < nx[k + 1]; ++r) {
        const double pick = rng.Uniform(0, 1);
        if (pick < 0.3) {  // a delayed input: x'_r = u_c
          qp.A[k].row(r).setZero();
          qp.B[k].row(r).setZero();
          if (nu[k] > 0) qp.B[k](r, r % nu[k]) = 1.0;
          ++zero_rows_a;
        } else if (pick < 0.5) {
          qp.B[k].row(r).setZero();
          ++zero_rows_b;
        }
      }
    }
    for (int k = 0; k <= N; ++k)
      for (int c = 0; c < nx[k]; ++c)
        if (ng[k] > 0 && rng.Uniform(0, 1) < 0.5) qp.C[k].col(c).setZero(), ++zero_cols_c;
    AddRandomConstraints(rng, &qp, true);
    const int fix = std::max(1, nx[N] / 3);
    qp.x_lo[N].head(fix) = qp.x_hi[N].head(fix) = 0.1 * rng.Normal(fix, 1);
    RiccatiQpSolver solver(Tight());
    RiccatiQpSolution sol;
    ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved) << "seed " << seed;
    EXPECT_LT((sol.x[N].head(fix) - qp.x_lo[N].head(fix)).lpNorm<Eigen::Infinity>(), 1e-10);
    const DenseCheck c = CheckAgainstDenseKkt(qp, sol);
    ASSERT_TRUE(c.full_rank) << "seed " << seed;
    EXPECT_LT(c.primal_error, 1e-8) << "seed " << seed;
    EXPECT_LT(c.dual_error, 1e-8) << "seed " << seed;
    active += c.active;
  }
  // The seeds plant every kind of zero, and constraints are active.
  EXPECT_GT(zero_rows_a, 20);
  EXPECT_GT(zero_rows_b, 10);
  EXPECT_GT(zero_cols_c, 20);
  EXPECT_GT(active, 40);
}

// The MPC's stage sizes (nx 8 → 12 → 16, nu 4, 4 or 16 rows, as in the shipped dumps), so that
// the fixed-row-count kernels of stage_kernels.h run (4, 8, 12, 16 rows; RandomSizes' stages
// only reach 4), with the delayed inputs' zero rows and C's zero columns planted and x_N partly
// fixed: against the dense KKT system, and the small kernels against Eigen's products
// (RiccatiQpOptions::small_kernels off) on the same QP.
TEST(RiccatiQpTest, MpcSizedStagesMatchDenseKktWithEitherKernels) {
  int active = 0;
  for (unsigned seed = 80; seed < 86; ++seed) {
    Rng rng(seed);
    const int N = rng.Int(4, 8);
    std::vector<int> nx(N + 1, 16), nu(N + 1, 4), ng(N + 1, 4);
    nx[0] = 8, nx[1] = 12, nu[N] = 0, ng[N] = 0;
    for (int k = 0; k < N && k < 3; ++k) ng[k] = 16;
    StageQp qp = RandomDynamics(rng, nx, nu, ng);
    for (int k = 0; k < N; ++k) {
      // The last four states of a 16-state stage are the delayed input: zero rows of A, B = I.
      for (int r = 12; r < nx[k + 1]; ++r) {
        qp.A[k].row(r).setZero();
        qp.B[k].row(r).setZero();
        qp.B[k](r, r - 12) = 1.0;
      }
    }
    for (int k = 0; k <= N; ++k)
      for (int c = 4; c < nx[k]; ++c) qp.C[k].col(c).setZero();
    AddRandomConstraints(rng, &qp, true);
    qp.x_lo[N].head(4) = qp.x_hi[N].head(4) = 0.1 * rng.Normal(4, 1);
    RiccatiQpOptions eigen = Tight();
    eigen.small_kernels = false;
    RiccatiQpSolver small_solver(Tight()), eigen_solver(eigen);
    RiccatiQpSolution sol, sol_eigen;
    const QpStatus status = small_solver.Solve(qp, &sol);
    ASSERT_EQ(eigen_solver.Solve(qp, &sol_eigen), status) << "seed " << seed;
    if (status == QpStatus::kInfeasible) continue;
    ASSERT_EQ(status, QpStatus::kSolved) << "seed " << seed;
    const DenseCheck c = CheckAgainstDenseKkt(qp, sol);
    ASSERT_TRUE(c.full_rank) << "seed " << seed;
    EXPECT_LT(c.primal_error, 1e-8) << "seed " << seed;
    EXPECT_LT(c.dual_error, 1e-8) << "seed " << seed;
    double diff = 0;
    for (int k = 0; k <= N; ++k)
      diff = std::max({diff, (sol.x[k] - sol_eigen.x[k]).lpNorm<Eigen::Infinity>(),
                       (sol.u[k] - sol_eigen.u[k]).lpNorm<Eigen::Infinity>()});
    EXPECT_LT(diff, 1e-9) << "seed " << seed;
    EXPECT_NEAR(sol.objective, sol_eigen.objective, 1e-10 * std::max(1.0, std::abs(sol.objective)));
    active += c.active;
  }
  EXPECT_GT(active, 20);
}

// The small-μ warm start's adaptive fraction to the boundary (RiccatiQpOptions::
// warm_adaptive_boundary, issue 29's fifth round) in the closed loop's situation: the previous
// QP's solution as the guess for a perturbed QP (its initial state and gradients moved), on
// MPC-sized stages with active bounds and rows, soft rows and a partly fixed x_N. With τ =
// max(0.995, 1 − μ / scale) and with the fixed 0.995 the Solve must reach the same point, the
// dense KKT system's (1e-8); where neither restarts (the guess's active multipliers can stop
// both starts' probe), the adaptive rule must not take more iterations in total and must take
// fewer on some seeds (a τ that is never used, or a step that overshoots the boundary, fails
// one of these).
TEST(RiccatiQpTest, AdaptiveFractionToBoundaryMatchesDenseKktFromAWarmStart) {
  int total_adaptive = 0, total_fixed = 0, fewer = 0, active = 0, warm = 0;
  for (unsigned seed = 90; seed < 120; ++seed) {
    Rng rng(seed);
    const int N = rng.Int(4, 8);
    std::vector<int> nx(N + 1, 16), nu(N + 1, 4), ng(N + 1, 4);
    nx[0] = 8, nx[1] = 12, nu[N] = 0, ng[N] = 0;
    StageQp qp = RandomDynamics(rng, nx, nu, ng);
    for (int k = 0; k < N; ++k)
      for (int r = 12; r < nx[k + 1]; ++r) {  // the delayed input
        qp.A[k].row(r).setZero();
        qp.B[k].row(r).setZero();
        qp.B[k](r, r - 12) = 1.0;
      }
    AddRandomConstraints(rng, &qp, true);
    for (int k = 0; k <= N; ++k) {  // the bounds wider: some active, most not (as in the MPC)
      qp.x_lo[k] *= 3, qp.x_hi[k] *= 3, qp.u_lo[k] *= 3, qp.u_hi[k] *= 3;
    }
    qp.x_lo[N].head(4) = qp.x_hi[N].head(4) = 0.1 * rng.Normal(4, 1);
    RiccatiQpSolver first(Tight());
    RiccatiQpSolution previous;
    const QpStatus status = first.Solve(qp, &previous);
    if (status == QpStatus::kInfeasible) continue;
    ASSERT_EQ(status, QpStatus::kSolved) << seed;
    // The next QP: a slightly different initial state and cost.
    StageQp next = qp;
    for (int k = 0; k <= N; ++k) {
      next.q[k] += 0.01 * rng.Normal(nx[k], 1);
      next.r[k] += 0.01 * rng.Normal(nu[k], 1);
    }
    if (std::isfinite(next.x_lo[0][0]) && next.x_lo[0][0] == next.x_hi[0][0])
      next.x_lo[0] = next.x_hi[0] = next.x_lo[0] + 0.01 * rng.Normal(nx[0], 1);
    RiccatiQpOptions fixed_options = Tight();
    fixed_options.warm_adaptive_boundary = false;
    RiccatiQpSolver adaptive(Tight()), fixed(fixed_options);
    RiccatiQpSolution a = previous, f = previous;  // the previous solution as the guess
    const QpStatus sa = adaptive.Solve(next, &a);
    ASSERT_EQ(fixed.Solve(next, &f), sa) << seed;
    if (sa == QpStatus::kInfeasible) continue;
    ASSERT_EQ(sa, QpStatus::kSolved) << seed;
    // Both restart (from the cold point, with τ = 0.995) or neither: the guess's active sides
    // can carry multipliers far above μ₀ / s, and the probe then stops either start.
    ASSERT_EQ(a.restarted, f.restarted) << seed;
    if (a.restarted) {
      EXPECT_EQ(a.iterations, f.iterations) << seed;
      continue;
    }
    ++warm;
    const DenseCheck c = CheckAgainstDenseKkt(next, a);
    ASSERT_TRUE(c.full_rank) << seed;
    EXPECT_LT(c.primal_error, 1e-8) << seed;
    EXPECT_LT(c.dual_error, 1e-8) << seed;
    double diff = 0;
    for (int k = 0; k <= N; ++k)
      diff = std::max({diff, (a.x[k] - f.x[k]).lpNorm<Eigen::Infinity>(),
                       (a.u[k] - f.u[k]).lpNorm<Eigen::Infinity>()});
    EXPECT_LT(diff, 1e-8) << seed;
    total_adaptive += a.iterations, total_fixed += f.iterations;
    fewer += a.iterations < f.iterations;
    active += c.active;
  }
  std::cout << "warm start, adaptive / fixed fraction to the boundary: " << total_adaptive
            << " / " << total_fixed << " iterations on " << warm
            << " QPs solved from the warm start, fewer on " << fewer << "\n";
  EXPECT_GE(warm, 5);
  EXPECT_LE(total_adaptive, total_fixed);
  EXPECT_GE(fewer, 3);
  EXPECT_GT(active, 10);
}

TEST(RiccatiQpTest, InfeasibleHardAndAnalyticSoftSlack) {
  RiccatiQpSolver solver;
  RiccatiQpSolution sol;
  EXPECT_EQ(solver.Solve(OneDimensional(false), &sol), QpStatus::kInfeasible);
  // The same bound as an x bound on x_1.
  StageQp xb = OneDimensional(false);
  xb.g_lo[1].setConstant(-kInf);
  xb.x_lo[1].setConstant(1.5);
  EXPECT_EQ(solver.Solve(xb, &sol), QpStatus::kInfeasible);
  // A random problem whose x_N bound is beyond what the input bounds can reach.
  Rng rng(7);
  std::vector<int> nx, nu, ng;
  RandomSizes(rng, 5, &nx, &nu, &ng);
  StageQp big = RandomDynamics(rng, nx, nu, ng);
  AddRandomConstraints(rng, &big, false);
  big.x_lo[0] = big.x_hi[0] = Eigen::VectorXd::Zero(nx[0]);
  big.x_lo[5][0] = 1e3;
  EXPECT_EQ(solver.Solve(big, &sol), QpStatus::kInfeasible) << sol.iterations;
  // Soft: min ½u² + ½·10ξ² + ξ with ξ = 1.5 − u: the unconstrained u = 16/11 > 1, so u = 1,
  // ξ = 0.5, λ_g = 10·0.5 + 1 = 6 and λ_u,hi = 6 − 1 = 5.
  solver.mutable_options().tolerance = 1e-11;
  ASSERT_EQ(solver.Solve(OneDimensional(true), &sol), QpStatus::kSolved);
  EXPECT_NEAR(sol.u[0][0], 1, 1e-9);
  EXPECT_NEAR(sol.slack[1][0], 0.5, 1e-9);
  EXPECT_NEAR(sol.lam_g_lo[1][0], 6, 1e-9);
  EXPECT_NEAR(sol.lam_u_hi[0][0], 5, 1e-9);
  EXPECT_NEAR(sol.objective, 0.5 + 0.5 * 10 * 0.25 + 0.5, 1e-9);
}


TEST(RiccatiQpTest, RespectsIterationCap) {
  const StageQp qp = TargetProblem(7, 8, 4, 4, 3);
  RiccatiQpOptions o;
  o.max_iterations = 2;
  RiccatiQpSolver solver(o);
  RiccatiQpSolution sol;
  EXPECT_EQ(solver.Solve(qp, &sol), QpStatus::kIterationLimit);
  EXPECT_EQ(sol.iterations, 2);
  solver.mutable_options().max_iterations = 50;
  EXPECT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved);
  EXPECT_GT(sol.iterations, 2);
}

// The wall-clock budget (solver.max_wall_time_s for rti / sqp): a budget no iteration fits in
// ends the solve at its first check, capped, with an iterate; an ample one changes nothing.
TEST(RiccatiQpTest, RespectsWallTimeCap) {
  const StageQp qp = TargetProblem(7, 8, 4, 4, 3);
  RiccatiQpOptions o;
  o.max_wall_time_s = 1e-12;
  RiccatiQpSolver solver(o);
  RiccatiQpSolution sol;
  EXPECT_EQ(solver.Solve(qp, &sol), QpStatus::kIterationLimit);
  EXPECT_EQ(sol.iterations, 0);
  EXPECT_TRUE(AllFiniteStages(sol.x) && AllFiniteStages(sol.u));
  solver.mutable_options().max_wall_time_s = 3600;
  RiccatiQpSolution ample;
  EXPECT_EQ(solver.Solve(qp, &ample), QpStatus::kSolved);
  RiccatiQpSolver uncapped{RiccatiQpOptions{}};
  RiccatiQpSolution free;
  ASSERT_EQ(uncapped.Solve(qp, &free), QpStatus::kSolved);
  EXPECT_EQ(ample.iterations, free.iterations);
  EXPECT_EQ(ample.objective, free.objective);
  o.max_wall_time_s = 0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
}

TEST(RiccatiQpTest, WarmStartSameAnswerNoMoreIterations) {
  for (unsigned seed : {4u, 5u, 6u}) {
    const StageQp qp = TargetProblem(10, 8, 4, 4, seed);
    RiccatiQpOptions o = Tight();
    o.warm_start = false;
    RiccatiQpSolver cold(o);
    RiccatiQpSolution cold_sol, warm_sol;
    ASSERT_EQ(cold.Solve(qp, &cold_sol), QpStatus::kSolved);
    warm_sol = cold_sol;
    // The default small-μ start (kSmallMu): on these problems the multipliers of the active
    // sides are far above its λ = μ₀ / s, its probe stops it and the Solve restarts from the
    // cold point, so it may take up to warm_probe_iterations more than the cold rule below.
    RiccatiQpSolver warm(Tight());
    ASSERT_EQ(warm.Solve(qp, &warm_sol), QpStatus::kSolved);
    EXPECT_LE(warm_sol.iterations,
              cold_sol.iterations + (warm_sol.restarted ? Tight().warm_probe_iterations : 0));
    std::cout << "warm start: " << warm_sol.iterations << " iterations"
              << (warm_sol.restarted ? " (restarted)" : "") << ", cold " << cold_sol.iterations
              << "\n";
    for (int k = 0; k <= qp.horizon; ++k)
      EXPECT_LT((warm_sol.u[k] - cold_sol.u[k]).lpNorm<Eigen::Infinity>(), 1e-8);
    EXPECT_NEAR(warm_sol.objective, cold_sol.objective, 1e-9 * std::abs(cold_sol.objective));
    // The same guess with the cold point's slacks and multipliers (kCold, the rule before the
    // small-μ start): the same answer in no more iterations than the cold start.
    RiccatiQpOptions old_rule = Tight();
    old_rule.warm_initial_point = RiccatiQpOptions::InitialPoint::kCold;
    RiccatiQpSolver warm_old(old_rule);
    RiccatiQpSolution old_sol = cold_sol;
    ASSERT_EQ(warm_old.Solve(qp, &old_sol), QpStatus::kSolved);
    EXPECT_FALSE(old_sol.restarted);
    EXPECT_LE(old_sol.iterations, cold_sol.iterations);
    std::cout << "  warm start with kCold: " << old_sol.iterations << " iterations\n";
    for (int k = 0; k <= qp.horizon; ++k)
      EXPECT_LT((warm_sol.u[k] - old_sol.u[k]).lpNorm<Eigen::Infinity>(), 1e-8);
  }
}

TEST(RiccatiQpTest, EqualityBoundsAndRowsAreMet) {
  StageQp qp = TargetProblem(8, 6, 3, 2, 9);
  const Eigen::VectorXd target = Eigen::VectorXd::LinSpaced(6, -0.2, 0.3);
  qp.x_lo[8] = qp.x_hi[8] = target;
  for (int k = 0; k <= 8; ++k) {  // the rows hard, row 0 of stage 3 an equality
    qp.soft_quadratic[k].setZero();
    qp.soft_linear[k].setZero();
    qp.g_lo[k].setConstant(-kInf);
    qp.g_hi[k].setConstant(kInf);
  }
  qp.g_lo[3][0] = qp.g_hi[3][0] = 0.05;
  for (int k = 0; k < 8; ++k) {  // inputs loose enough to reach the target
    qp.u_lo[k].setConstant(-10);
    qp.u_hi[k].setConstant(10);
  }
  RiccatiQpSolver solver;  // default tolerance 1e-9
  RiccatiQpSolution sol;
  ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved);
  std::cout << "equality rows: " << sol.iterations << " iterations\n";
  EXPECT_LT((sol.x[8] - target).lpNorm<Eigen::Infinity>(), 1e-8);
  EXPECT_NEAR((qp.C[3].row(0) * sol.x[3] + qp.D[3].row(0) * sol.u[3]).value(), 0.05, 1e-8);
  EXPECT_LT((sol.x[0] - qp.x_lo[0]).lpNorm<Eigen::Infinity>(), 1e-8);
  solver.mutable_options() = Tight();
  ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved);
  const DenseCheck c = CheckAgainstDenseKkt(qp, sol);
  ASSERT_TRUE(c.full_rank);
  EXPECT_LT(c.primal_error, 1e-8) << c.strictness;
}

TEST(RiccatiQpTest, SecondSolveDoesNotAllocateAndNaNFails) {
  StageQp qp = TargetProblem(7, 16, 4, 6, 11);
  RiccatiQpSolver solver;
  RiccatiQpSolution sol;
  ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved);
  qp.q[3] *= 1.1;  // new data, same sizes; warm start on (default)
  qp.x_lo[0] = qp.x_hi[0] = qp.x_lo[0] * 0.9;
  const long before = testing::AllocationCount();
  const QpStatus status = solver.Solve(qp, &sol);
  const long allocations = testing::AllocationCount() - before;
  EXPECT_EQ(status, QpStatus::kSolved);
  EXPECT_EQ(allocations, 0);
  // Nor does a solve whose polish is accepted (the one above may be rejected).
  const ConstructedKkt c = MakeConstructedKkt(21);
  RiccatiQpSolver polishing;
  RiccatiQpSolution psol;
  ASSERT_EQ(polishing.Solve(c.qp, &psol), QpStatus::kSolved);
  const long before_polish = testing::AllocationCount();
  ASSERT_EQ(polishing.Solve(c.qp, &psol), QpStatus::kSolved);
  EXPECT_EQ(testing::AllocationCount() - before_polish, 0);
  EXPECT_TRUE(psol.polished);
  // Nor a small-μ warm start that restarts from the cold point (from the origin, as in
  // SmallMuWarmStartRestartsColdWhenItStalls).
  for (int k = 0; k <= c.qp.horizon; ++k) psol.x[k].setZero(), psol.u[k].setZero();
  const long before_restart = testing::AllocationCount();
  ASSERT_EQ(polishing.Solve(c.qp, &psol), QpStatus::kSolved);
  EXPECT_EQ(testing::AllocationCount() - before_restart, 0);
  EXPECT_TRUE(psol.restarted);
  // The counter does count Eigen allocations.
  const long probe = testing::AllocationCount();
  Eigen::VectorXd fresh(64);
  fresh.setZero();
  EXPECT_GT(testing::AllocationCount(), probe);

  qp.q[2][1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(solver.Solve(qp, &sol), QpStatus::kNumericalFailure);
  qp.q[2][1] = 0;
  qp.A[1](0, 0) = kInf;
  EXPECT_EQ(solver.Solve(qp, &sol), QpStatus::kNumericalFailure);
}

TEST(RiccatiQpTest, PrintsTiming) {
  for (int N : {7, 50}) {
    for (bool polish : {false, true}) {
      StageQp qp = TargetProblem(N, 16, 4, 6, 13);
      RiccatiQpOptions o;
      o.warm_start = false;
      o.polish = polish;
      RiccatiQpSolver solver(o);
      RiccatiQpSolution sol;
      ASSERT_EQ(solver.Solve(qp, &sol), QpStatus::kSolved);
      const int reps = N == 7 ? 200 : 40;
      // Process CPU time, less disturbed than wall time on a shared machine.
      const std::clock_t t0 = std::clock();
      for (int i = 0; i < reps; ++i) solver.Solve(qp, &sol);
      const double us = 1e6 * static_cast<double>(std::clock() - t0) / CLOCKS_PER_SEC / reps;
      std::cout << "N=" << N << " nx=16 nu=4 ng=6, polish " << polish << " (polished "
                << sol.polished << "): " << sol.iterations << " iterations, " << us
                << " us CPU/solve (cold)\n";
    }
  }
}

}  // namespace
}  // namespace softmpc
