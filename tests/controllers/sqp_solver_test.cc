// The structured back-end (optimal_control/sqp_solver.h) against Ipopt on the MPC family's own
// OCPs: the stage-wise form read off the Ocp must be the same problem, so SQP iterated to
// convergence reaches Ipopt's solution, and one RTI step from a solution stays there.
#include <gtest/gtest.h>

#include <iostream>

#include "controllers/mpc_controller.h"
#include "model/arm_data.h"
#include "model/kinematics.h"
#include "model/statics.h"
#include "optimal_control/ipopt_solver.h"
#include "optimal_control/ocp_terms.h"
#include "optimal_control/sqp_solver.h"

namespace softmpc {
namespace {

ArmModel Sopra() { return ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml"); }
std::string ConfigFile(const std::string& type) {
  return std::string(SOFTMPC_SOURCE_DIR) + "/config/controllers/" + type + ".yaml";
}
MpcOptions Shipped(const std::string& type, const ArmModel& model) {
  return LoadMpcOptions(type, model, YAML::LoadFile(ConfigFile(type)), ConfigFile(type));
}

// A state off equilibrium, moving, with pressures, and a reference the tip must travel to: the
// plan uses its inputs, the initial box and (for the obstacle variants) passes the sphere.
struct Instant {
  Observation obs;
  ReferencePreview ref;
};
Instant MakeInstant(const ArmModel& model, int horizon,
                    const Eigen::VectorXd& q = Eigen::Vector4d(0.3, -0.2, 0.5, 0.4)) {
  Instant in;
  const int nq = model.nq();
  in.obs.time_s = 0.0;
  in.obs.q = q;
  in.obs.dq = Eigen::VectorXd::Constant(nq, 0.05);
  in.obs.chamber_pressures = Eigen::VectorXd::Constant(model.num_chambers(), 20000.0);
  ArmData d = model.MakeData();
  Kinematics(model, d, in.obs.q);
  for (int k = 0; k <= horizon; ++k)
    in.ref.points.push_back(d.tip + Eigen::Vector3d(0.004 * k, 0.003 * k, 0.0));
  return in;
}

// Solves the MPC's OCP at one instant with Ipopt (tight tolerance) and with SQP to convergence,
// from the same cold start; returns the largest difference in the scaled variables.
double SqpAgainstIpopt(const std::string& type, MpcOptions o, const ArmModel& model,
                       const Instant& in) {
  o.solver_type = "ipopt";
  o.solver.tol = 1e-10;
  o.solver.acceptable_tol = 1e-10;
  o.solver.constr_viol_tol = 1e-10;
  o.solver.max_iter = 500;
  o.solver.max_cpu_time_s = o.solver.max_wall_time_s = 60;
  o.disturbance.enabled = false;  // the same OCP for both, no estimator state between them
  MpcController ipopt(model, o);
  MpcOptions s = o;
  s.solver_type = "sqp";
  s.sqp.type = "sqp";
  s.sqp.max_iterations = 200;
  s.sqp.step_tolerance = 1e-11;
  s.sqp.cost_tolerance = 1e-16;
  s.sqp.qp.tolerance = 1e-10;
  s.sqp.qp.max_iterations = 100;
  MpcController sqp(model, s);
  ipopt.Reset(in.obs);
  sqp.Reset(in.obs);
  ipopt.Compute(in.obs, in.ref);
  sqp.Compute(in.obs, in.ref);
  EXPECT_FALSE(ipopt.stats().fallback) << type << ": " << ToString(ipopt.stats().status);
  EXPECT_FALSE(sqp.stats().fallback) << type << ": " << ToString(sqp.stats().status);
  EXPECT_EQ(sqp.stats().status, SolveStatus::kSolved) << type;
  const Eigen::VectorXd& zi = ipopt.solution().z;
  const Eigen::VectorXd& zs = sqp.solution().z;
  if (zi.size() != zs.size()) return 1e9;
  const Eigen::VectorXd& scale = ipopt.ocp().variable_scale;
  Eigen::Index worst = 0;
  const double diff = ((zi - zs).array() / scale.array()).abs().maxCoeff(&worst);
  std::cout << "worst index " << worst << " of " << zi.size() << " (inputs from "
            << ipopt.ocp().dims().u_offset(0) << "): " << zi[worst] << " vs " << zs[worst] << "\n";
  const double cost_rel = std::abs(ipopt.solution().cost - sqp.solution().cost) /
                          std::max(1e-12, std::abs(ipopt.solution().cost));
  std::cout.precision(12);
  std::cout << "[sqp vs ipopt] " << type << ": max scaled difference " << diff
            << ", cost " << ipopt.solution().cost << " vs " << sqp.solution().cost
            << " (rel " << cost_rel << "), " << sqp.solution().iterations << " QP iterations\n";
  // Ipopt relaxes its bounds by bound_relax_factor (1e-8, relative): at a solution with active
  // bounds it sits that far beyond them, where the cost gradient is not zero.
  EXPECT_LT(cost_rel, 1e-7) << type;
  return diff;
}

TEST(SqpSolver, ConvergedSqpReachesIpoptsSolutionForRobustMpc) {
  const ArmModel model = Sopra();
  const MpcOptions o = Shipped("robust_mpc", model);
  EXPECT_LT(SqpAgainstIpopt("robust_mpc", o, model, MakeInstant(model, o.horizon)), 1e-6);
}

TEST(SqpSolver, ConvergedSqpReachesIpoptsSolutionForPressureMpc) {
  const ArmModel model = Sopra();
  const MpcOptions o = Shipped("pressure_mpc", model);
  EXPECT_LT(SqpAgainstIpopt("pressure_mpc", o, model, MakeInstant(model, o.horizon)), 1e-6);
}

// obstacle_mpc near the sphere: Ipopt itself ends this instance in a numerical failure (its
// last iterate is what it returns), and SQP on the convexified penalty converges only linearly
// (the dropped negative curvature), so the test is the cost: SQP's is Ipopt's to 1e-7.
TEST(SqpSolver, SqpOnTheConvexifiedPenaltyReachesIpoptsCostForObstacleMpcNearTheSphere) {
  const ArmModel model = Sopra();
  MpcOptions o = Shipped("obstacle_mpc", model);
  const Instant in = MakeInstant(model, o.horizon);
  o.obstacles.centers = {in.ref.points.back() + Eigen::Vector3d(0.0, 0.04, 0.0)};
  o.solver_type = "ipopt";
  o.solver.tol = 1e-10;
  o.solver.max_iter = 500;
  // Converged solutions compared, not the clock: the shipped 1 s caps cut Ipopt short on a
  // loaded machine (seen once, 1.5 s under a parallel paper run).
  o.solver.max_cpu_time_s = o.solver.max_wall_time_s = 60;
  o.disturbance.enabled = false;
  MpcController ipopt(model, o);
  MpcOptions s = o;
  s.solver_type = s.sqp.type = "sqp";
  s.sqp.max_iterations = 200;
  s.sqp.step_tolerance = 1e-11;
  s.sqp.cost_tolerance = 1e-16;
  s.sqp.qp.tolerance = 1e-10;
  MpcController sqp(model, s);
  ipopt.Reset(in.obs);
  sqp.Reset(in.obs);
  ipopt.Compute(in.obs, in.ref);
  sqp.Compute(in.obs, in.ref);
  const double ci = ipopt.solution().cost, cs = sqp.solution().cost;
  std::cout.precision(12);
  std::cout << "[sqp vs ipopt] obstacle_mpc cost " << ci << " vs " << cs << "\n";
  EXPECT_LT(std::abs(ci - cs), 1e-7 * std::abs(ci));
  EXPECT_LE(sqp.ocp().MaxViolation(sqp.solution().z), 1e-9);
}

// The joint set's rows are soft rows of the Ocp (exact L1/L2 slack): Ipopt gets a slack variable
// per row, the structured QP the same rows as its own soft rows.
TEST(SqpSolver, ConvergedSqpReachesIpoptsSolutionForSoftMpcWithActiveSlack) {
  const ArmModel model = Sopra();
  MpcOptions o = Shipped("soft_mpc", model);
  // The instant's configuration 2 cm beyond the upper face of the shipped set (found from the
  // config's spheres) in q_1, so that the slack penalty (its quadratic and Huber parts) is active
  // in the plan: the initial box (±4 mm) keeps x_0 outside.
  MpcController probe(model, o);
  const JointSet& set = probe.joint_set();
  ASSERT_GT(set.A.rows(), 0);
  Eigen::VectorXd q = 0.5 * (set.q_lower + set.q_upper);
  q[0] = set.q_upper[0] + 0.005;
  const Instant in = MakeInstant(model, o.horizon, q);
  const double worst = (set.A * in.obs.q - set.b).maxCoeff();
  ASSERT_GT(worst, 0.0);
  EXPECT_LT(SqpAgainstIpopt("soft_mpc", o, model, in), 1e-6);
}

TEST(SqpSolver, OneRealTimeIterationFromTheSolutionStaysThere) {
  const ArmModel model = Sopra();
  MpcOptions o = Shipped("robust_mpc", model);
  o.disturbance.enabled = false;
  o.solver_type = "sqp";
  o.sqp.type = "sqp";
  o.sqp.max_iterations = 200;
  o.sqp.step_tolerance = 1e-11;
  // Converged on the step alone: the cost is flat to rounding (|∇f·Δz| ~ 1e-15) while the
  // iterate is still 1e-6 from the KKT point, where the full-step map contracts slowly.
  o.sqp.cost_tolerance = 0;
  o.sqp.qp.tolerance = 1e-10;
  MpcController c(model, o);
  const Instant in = MakeInstant(model, o.horizon);
  c.Reset(in.obs);
  c.Compute(in.obs, in.ref);
  ASSERT_FALSE(c.stats().fallback);
  // The same OCP, solved by one RTI step warm-started at the converged solution: a fixed point.
  Ocp& ocp = const_cast<Ocp&>(c.ocp());
  SqpOptions rti;
  rti.type = "rti";
  rti.qp.tolerance = 1e-10;
  SqpSolver solver(rti);
  OcpSolution sol = c.solution();
  ASSERT_EQ(solver.Solve(ocp, &sol), SolveStatus::kSolved);
  const double diff =
      ((sol.z - c.solution().z).array() / ocp.variable_scale.array()).abs().maxCoeff();
  EXPECT_LT(diff, 1e-7);
  EXPECT_EQ(solver.sqp_iterations(), 1);
  // The valves' dead time + lag (0.1 s at 15 Hz: m = 1 whole step, a fractional rest acting
  // through B_1): u_j sits in stage j + 1, stage 0 has no input, and the delay line holds the
  // one earlier input the fractional rest and the rate rows need.
  EXPECT_EQ(solver.dead_time_shift(), 1);
  EXPECT_EQ(solver.delay_line(), 1);
  EXPECT_EQ(solver.qp().horizon, ocp.dims().horizon + 1);
  EXPECT_EQ(solver.qp().nx[0], ocp.dims().nx);
  EXPECT_EQ(solver.qp().nu[0], 0);
  EXPECT_EQ(solver.qp().nx[2], ocp.dims().nx + ocp.dims().nu);
  EXPECT_EQ(solver.qp().nx[ocp.dims().horizon + 1], ocp.dims().nu);  // only u_{N−1}
  // The delay-line form of the same Ocp: u_{k−1} and u_{k−2} in the state, the same step.
  rti.dead_time = "delay_line";
  SqpSolver line(rti);
  OcpSolution sol_line = c.solution();
  ASSERT_EQ(line.Solve(ocp, &sol_line), SolveStatus::kSolved);
  EXPECT_EQ(line.dead_time_shift(), 0);
  EXPECT_EQ(line.delay_line(), 2);
  EXPECT_EQ(line.qp().nx[2], ocp.dims().nx + 2 * ocp.dims().nu);
  EXPECT_LT(((sol_line.z - sol.z).array() / ocp.variable_scale.array()).abs().maxCoeff(), 1e-8);
}

// rti with n iterations is n steps of sqp (the first full, then the line search) whose fixed
// count is the method: kSolved, where sqp capped at n reports the cap.
TEST(SqpSolver, RtiWithTwoIterationsIsTwoSqpStepsAndSolved) {
  const ArmModel model = Sopra();
  MpcOptions o = Shipped("robust_mpc", model);
  o.disturbance.enabled = false;
  o.solver_type = "ipopt";
  MpcController c(model, o);
  const Instant in = MakeInstant(model, o.horizon);
  c.Reset(in.obs);
  c.Compute(in.obs, in.ref);
  Ocp& ocp = const_cast<Ocp&>(c.ocp());
  OcpSolution start;
  start.z = Eigen::VectorXd::Zero(ocp.dims().num_vars());
  SqpOptions rti;
  rti.type = "rti";
  rti.rti_iterations = 2;
  SqpOptions sqp = rti;
  sqp.type = "sqp";
  sqp.max_iterations = 2;
  SqpSolver a(rti), b(sqp);
  OcpSolution sa = start, sb = start;
  EXPECT_EQ(a.Solve(ocp, &sa), SolveStatus::kSolved);
  EXPECT_EQ(b.Solve(ocp, &sb), SolveStatus::kIterationLimit);
  EXPECT_EQ(a.sqp_iterations(), 2);
  EXPECT_EQ((sa.z - sb.z).cwiseAbs().maxCoeff(), 0.0);
  // And the second step improved on the first.
  SqpOptions one = rti;
  one.rti_iterations = 1;
  SqpSolver d(one);
  OcpSolution s1 = start;
  EXPECT_EQ(d.Solve(ocp, &s1), SolveStatus::kSolved);
  EXPECT_LT(sa.cost, s1.cost);
}

TEST(SqpSolver, StageQpIsTheOcpsDynamicsAndRows) {
  // The stage-wise QP read off the Ocp reproduces the Ocp's rows: at the solution, the QP's
  // dynamics hold and the general rows give the Ocp's row values (scaled).
  const ArmModel model = Sopra();
  MpcOptions o = Shipped("pressure_mpc", model);
  o.disturbance.enabled = false;
  o.solver_type = "rti";
  MpcController c(model, o);
  const Instant in = MakeInstant(model, o.horizon);
  c.Reset(in.obs);
  c.Compute(in.obs, in.ref);
  ASSERT_FALSE(c.stats().fallback);
  Ocp& ocp = const_cast<Ocp&>(c.ocp());
  SqpSolver s{SqpOptions{}};
  OcpSolution sol = c.solution();
  ASSERT_EQ(s.Solve(ocp, &sol), SolveStatus::kSolved);
  const StageQp& qp = s.qp();
  const RiccatiQpSolution& y = s.qp_solution();
  double dyn = 0;
  for (int k = 0; k < qp.horizon; ++k)
    dyn = std::max(dyn, (y.x[k + 1] - qp.A[k] * y.x[k] - qp.B[k] * y.u[k] - qp.b[k])
                            .cwiseAbs()
                            .maxCoeff());
  EXPECT_LT(dyn, 1e-8);
  // The same z through the Ocp: its equality rows (dynamics) hold to the same order.
  Eigen::VectorXd g(ocp.constraints.num_rows());
  ocp.ConstraintValues(sol.z, g);
  EXPECT_LT(ocp.MaxViolation(sol.z), 1e-8);
  // Every general row of the QP is inside its bounds at the QP's solution.
  for (int k = 0; k <= qp.horizon; ++k) {
    const Eigen::VectorXd r = qp.C[k] * y.x[k] + qp.D[k] * y.u[k];
    for (int i = 0; i < qp.ng[k]; ++i) {
      EXPECT_GE(r[i], qp.g_lo[k][i] - 1e-8);
      EXPECT_LE(r[i], qp.g_hi[k][i] + 1e-8);
    }
  }
}

// A term with no convex model of its own: the QP would be non-convex, so the Ocp is refused
// (kInvalidInput) rather than solved on a guess; the same Ocp without it is solved.
class ConcaveTerm : public OcpTerm {
 public:
  std::string name() const override { return "concave"; }
  bool ActiveAt(int k, int horizon) const override { return k < horizon; }
  HessianKind hessian_kind() const override { return HessianKind::kExact; }
  bool convex() const override { return false; }
  double Evaluate(int, const Eigen::Ref<const Eigen::VectorXd>& w, Eigen::VectorXd* grad,
                  Eigen::MatrixXd* hess) override {
    if (grad) (*grad)[0] -= 2 * w[0];
    if (hess) (*hess)(0, 0) -= 2;
    return -w[0] * w[0];
  }
};

TEST(SqpSolver, AnOcpWithATermWithoutAConvexModelIsRefused) {
  OcpDims d;
  d.horizon = 2;
  d.nq = 1;
  d.nx = 2;
  d.nu = 1;
  auto build = [&](bool concave) {
    auto ocp = std::make_unique<Ocp>(d);
    ocp->Add(std::make_unique<InputRegularizationTerm>(Eigen::VectorXd::Ones(1)));
    ocp->Add(std::make_unique<JointTrackingTerm>(Eigen::VectorXd::Ones(1), Eigen::VectorXd::Ones(1)));
    if (concave) ocp->Add(std::make_unique<ConcaveTerm>());
    auto& c = ocp->constraints;
    int r = 0;
    for (int k = 0; k < d.horizon; ++k)
      for (int i = 0; i < d.nx; ++i, ++r) {
        c.row.push_back(r), c.col.push_back(d.x_offset(k + 1) + i), c.value.push_back(1.0);
        c.row.push_back(r), c.col.push_back(d.x_offset(k) + i), c.value.push_back(-1.0);
        c.row.push_back(r), c.col.push_back(d.u_offset(k)), c.value.push_back(-0.1);
      }
    c.lower = c.upper = Eigen::VectorXd::Zero(r);
    return ocp;
  };
  OcpSolution sol;
  auto plain = build(false);
  EXPECT_EQ(SqpSolver{SqpOptions{}}.Solve(*plain, &sol), SolveStatus::kSolved);
  auto concave = build(true);
  EXPECT_EQ(SqpSolver{SqpOptions{}}.Solve(*concave, &sol), SolveStatus::kInvalidInput);
}

TEST(SqpSolver, AnOcpThatIsNotStageWiseIsRefused) {
  // A row coupling x_0 and x_2 has no stage: kInvalidInput, not a wrong answer.
  OcpDims d;
  d.horizon = 3;
  d.nq = 1;
  d.nx = 2;
  d.nu = 1;
  Ocp ocp(d);
  ocp.Add(std::make_unique<InputRegularizationTerm>(Eigen::VectorXd::Ones(1)));
  ocp.Add(std::make_unique<VelocityRegularizationTerm>(Eigen::VectorXd::Ones(1)));
  auto& c = ocp.constraints;
  int r = 0;
  for (int k = 0; k < d.horizon; ++k)
    for (int i = 0; i < d.nx; ++i, ++r) {
      c.row.push_back(r), c.col.push_back(d.x_offset(k + 1) + i), c.value.push_back(1.0);
      c.row.push_back(r), c.col.push_back(d.x_offset(k) + i), c.value.push_back(-1.0);
      c.row.push_back(r), c.col.push_back(d.u_offset(k)), c.value.push_back(-0.1);
    }
  c.lower = c.upper = Eigen::VectorXd::Zero(r);
  SqpSolver ok{SqpOptions{}};
  OcpSolution sol;
  EXPECT_EQ(ok.Solve(ocp, &sol), SolveStatus::kSolved);
  c.row.push_back(r), c.col.push_back(d.x_offset(0)), c.value.push_back(1.0);
  c.row.push_back(r), c.col.push_back(d.x_offset(2)), c.value.push_back(1.0);
  c.lower.conservativeResize(r + 1);
  c.upper.conservativeResize(r + 1);
  c.lower[r] = -1.0;
  c.upper[r] = 1.0;
  SqpSolver refused{SqpOptions{}};
  EXPECT_EQ(refused.Solve(ocp, &sol), SolveStatus::kInvalidInput);
}

}  // namespace
}  // namespace softmpc
