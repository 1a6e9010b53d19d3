// Soft rows of an Ocp (ocp.h): the penalty and its one-sided slope, the feasibility measure that
// ignores them, and every back-end solving the same exact L1/L2 slack problem, checked against
// closed forms.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

#include "optimal_control/ipopt_solver.h"
#include "optimal_control/ocp.h"
#include "optimal_control/sqp_solver.h"

namespace softmpc {
namespace {

// (x_N − target)² at the last node.
class TerminalSquare : public OcpTerm {
 public:
  explicit TerminalSquare(double target) : target_(target) {}
  std::string name() const override { return "terminal_square"; }
  bool ActiveAt(int k, int horizon) const override { return k == horizon; }
  HessianKind hessian_kind() const override { return HessianKind::kExact; }
  double Evaluate(int, const Eigen::Ref<const Eigen::VectorXd>& w, Eigen::VectorXd* grad,
                  Eigen::MatrixXd* hess) override {
    const double e = w[0] - target_;
    if (grad) (*grad)[0] += 2 * e;
    if (hess) (*hess)(0, 0) += 2;
    return e * e;
  }

 private:
  double target_;
};

// State [q, q̇]: q_1 = q_0 + u_0, q̇_1 = q̇_0, x_0 = 0, cost (q_1 − 2)², one soft row
// lower ≤ q_1 ≤ upper with slack cost ½ Z ξ² + ζ ξ.
std::unique_ptr<Ocp> OneStep(double lower, double upper, double Z, double zeta) {
  OcpDims dims;
  dims.horizon = 1, dims.nx = 2, dims.nu = 1, dims.nq = 1;
  auto ocp = std::make_unique<Ocp>(dims);
  ocp->Add(std::make_unique<TerminalSquare>(2.0));
  ocp->u_prev = Eigen::VectorXd::Zero(1);
  ocp->z_lower.head(2).setZero();
  ocp->z_upper.head(2).setZero();
  auto& c = ocp->constraints;
  // Rows 0, 1: the dynamics; row 2: the soft row on q_1.
  const int x0 = dims.x_offset(0), x1 = dims.x_offset(1), u0 = dims.u_offset(0);
  c.row = {0, 0, 0, 1, 1, 2};
  c.col = {x1, x0, u0, x1 + 1, x0 + 1, x1};
  c.value = {1.0, -1.0, -1.0, 1.0, -1.0, 1.0};
  c.lower = Eigen::Vector3d(0.0, 0.0, lower);
  c.upper = Eigen::Vector3d(0.0, 0.0, upper);
  c.soft_quadratic = Eigen::Vector3d(0.0, 0.0, Z);
  c.soft_linear = Eigen::Vector3d(0.0, 0.0, zeta);
  return ocp;
}

double SolveWith(OcpSolver& solver, Ocp& ocp, OcpSolution* sol) {
  EXPECT_EQ(solver.Solve(ocp, sol), SolveStatus::kSolved) << solver.name();
  return sol->z[ocp.dims().x_offset(1)];
}

struct Case {
  double lower, upper, Z, zeta, expected;
};

// Stationarity 2 (x − 2) ± (Z ξ + ζ) = 0 on the violated side, or x on the boundary when ζ
// exceeds the cost's slope there (the exact L1 penalty).
std::vector<Case> Cases() {
  return {
      {-kInfinity, 1.0, 3.0, 1.0, (4.0 + 3.0 - 1.0) / 5.0},   // over the upper side: 1.2
      {-kInfinity, 1.0, 3.0, 3.0, 1.0},                        // ζ > 2 |x − 2|: on the side
      {2.5, 4.0, 3.0, 0.5, (4.0 + 2.5 * 3.0 + 0.5) / 5.0},     // under the lower side: 2.4
      {2.5, kInfinity, 0.0, 0.5, 2.25},                        // L1 only: 2 (x − 2) = ζ
      {1.0, 3.0, 3.0, 1.0, 2.0},                               // inside: the row is inactive
  };
}

TEST(SoftRows, IpoptRtiAndSqpSolveTheExactSlackProblem) {
  for (const Case& c : Cases()) {
    auto ocp = OneStep(c.lower, c.upper, c.Z, c.zeta);
    IpoptOptions io;
    io.tol = 1e-10;
    io.acceptable_tol = 1e-10;
    IpoptSolver ipopt(io);
    SqpOptions ro;
    ro.type = "rti";
    SqpSolver rti(ro);
    SqpOptions so;
    so.type = "sqp";
    SqpSolver sqp(so);
    for (OcpSolver* s : std::initializer_list<OcpSolver*>{&ipopt, &rti, &sqp}) {
      OcpSolution sol;
      const double x = SolveWith(*s, *ocp, &sol);
      EXPECT_NEAR(x, c.expected, 1e-6) << s->name() << " [" << c.lower << ", " << c.upper
                                       << "] Z " << c.Z << " zeta " << c.zeta;
      // The reported cost is the objective with the penalty at the optimal slack.
      const double xi = std::max({0.0, x - c.upper, c.lower - x});
      EXPECT_NEAR(sol.cost, (x - 2) * (x - 2) + (0.5 * c.Z * xi + c.zeta) * xi, 1e-6) << s->name();
      // A violated soft row is no infeasibility.
      EXPECT_LT(sol.max_violation, 1e-8) << s->name();
    }
  }
}

TEST(SoftRows, PenaltySlopeIsTheOneSidedDerivative) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  for (const Case& c : Cases()) {
    auto ocp = OneStep(c.lower, c.upper, c.Z, c.zeta);
    for (int trial = 0; trial < 20; ++trial) {
      Eigen::VectorXd z(ocp->dims().num_vars()), dz(z.size());
      for (int i = 0; i < z.size(); ++i) z[i] = 2.0 + 1.5 * n(rng), dz[i] = n(rng);
      z.head(2).setZero();
      if (trial == 0) z[ocp->dims().x_offset(1)] = std::isfinite(c.upper) ? c.upper : c.lower;
      double slope = 0;
      const double f = ocp->SoftPenalty(z, &dz, &slope);
      const double h = 1e-7;
      const Eigen::VectorXd zh = z + h * dz;
      const double fd = (ocp->SoftPenalty(zh) - f) / h;
      EXPECT_NEAR(slope, fd, 1e-5 * std::max(1.0, std::abs(fd))) << "trial " << trial;
      // The value: ½ Z ξ² + ζ ξ of the row's violation.
      const double x = z[ocp->dims().x_offset(1)];
      const double xi = std::max({0.0, x - c.upper, c.lower - x});
      EXPECT_NEAR(f, (0.5 * c.Z * xi + c.zeta) * xi, 1e-12);
    }
  }
}

TEST(SoftRows, MaxViolationIgnoresSoftRowsButNotHardOnes) {
  auto ocp = OneStep(-kInfinity, 1.0, 3.0, 1.0);
  Eigen::VectorXd z = Eigen::VectorXd::Zero(ocp->dims().num_vars());
  z[ocp->dims().x_offset(1)] = 1.5;
  z[ocp->dims().u_offset(0)] = 1.5;  // dynamics and x_0 met, soft row violated by 0.5
  EXPECT_EQ(ocp->MaxViolation(z), 0.0);
  ocp->constraints.soft_linear.setZero();
  ocp->constraints.soft_quadratic.setZero();  // now hard
  EXPECT_NEAR(ocp->MaxViolation(z), 0.5, 1e-12);
  EXPECT_EQ(ocp->SoftPenalty(z), 0.0);
}

}  // namespace
}  // namespace softmpc
