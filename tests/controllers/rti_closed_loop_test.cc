// Closed loop, the structured back-end against Ipopt on the same arm and the same controller
// options: the real-time iteration (one QP per step) tracks the circle and the square and avoids
// the obstacle as well as Ipopt's converged NLP, and its Compute does not allocate.
#include <gtest/gtest.h>

#include <iostream>
#include <memory>

#include "../common/allocation_counter.h"
#include "closed_loop.h"
#include "controllers/mpc_controller.h"
#include "model/residual_model.h"
#include "model/arm_data.h"
#include "model/kinematics.h"
#include "optimal_control/ocp_terms.h"

namespace softmpc {
namespace {

using testing::Circle;
using testing::LoopOptions;
using testing::LoopResult;
using testing::RunLoop;
using testing::Square;

ArmModel Sopra() { return ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml"); }
std::string ConfigFile(const std::string& type) {
  return std::string(SOFTMPC_SOURCE_DIR) + "/config/controllers/" + type + ".yaml";
}
MpcOptions Shipped(const std::string& type, const ArmModel& model) {
  return LoadMpcOptions(type, model, YAML::LoadFile(ConfigFile(type)), ConfigFile(type));
}

struct Pair {
  LoopResult ipopt, rti;
  LoopResult split;  ///< rti with its preparation phase (solver.split); steps 0 if not run
};

// valves: the plant with the arm file's valves (robust_mpc and pressure_mpc model them); else
// ideal valves.
Pair RunBoth(MpcOptions o, const ArmModel& model, LoopOptions lo, const std::string& what,
             bool valves = true, const std::string& structured = "rti") {
  const auto& v = model.params().valves.front();
  lo.plant.tau_s = valves ? v.tau_s : 0.0;
  lo.plant.dead_time_s = valves ? v.dead_time_s : 0.0;
  lo.du_max_pa = o.constraints.du_max_pa;
  Pair p;
  o.solver_type = "ipopt";
  MpcController ipopt(model, o);
  p.ipopt = RunLoop(ipopt, model, lo);
  o.solver_type = structured;
  o.sqp.type = structured;
  o.sqp.split = false;
  MpcController rti(model, o);
  p.rti = RunLoop(rti, model, lo);
  std::vector<const LoopResult*> runs{&p.ipopt, &p.rti};
  if (structured == "rti") {
    o.sqp.split = true;
    MpcController split(model, o);
    p.split = RunLoop(split, model, lo);
    runs.push_back(&p.split);
    // The harness called Prepare: every step after a plan was prepared (Compute one QP).
    int prepared = 0;
    for (double t : p.split.prepare_times_s) prepared += t > 0;
    EXPECT_GE(prepared, p.split.steps - 2) << what;
    // And each prepared Compute's QP found the tip's kinematics of nodes 1..N kept by Prepare
    // (the term's results are the same either way: ocp_terms_test).
    for (const auto& term : split.ocp().terms()) {
      if (const auto* tip = dynamic_cast<const TipTrackingTerm*>(term.get()))
        EXPECT_GE(tip->reused_kinematics(), static_cast<long>(o.horizon) * (prepared - 10)) << what;
    }
  }
  for (const auto* r : runs) {
    std::cout << "[rti vs ipopt] " << what << " "
              << (r == &p.ipopt ? "ipopt" : (r == &p.rti ? "rti  " : "split"))
              << ": rmse " << r->rmse_m * 1e3 << " mm, max " << r->max_error_m * 1e3
              << " mm, path ratio " << r->path_ratio << ", fallbacks " << r->fallbacks;
    if (r->min_obstacle_distance_m < 1e8)
      std::cout << ", min obstacle distance " << r->min_obstacle_distance_m * 1e3 << " mm";
    std::cout << ", solve p50 " << r->p50_solve_s() * 1e3 << " ms, max " << r->max_solve_s() * 1e3
              << " ms\n";
    EXPECT_EQ(r->inadmissible_commands, 0) << what;
    EXPECT_EQ(r->fallbacks, 0) << what;
  }
  return p;
}

// "As well": the RMSE within 5 % or 0.2 mm of Ipopt's, and no more zig-zag (path ratio); for
// rti with and without its preparation phase.
void ExpectAsWell(const Pair& p, const std::string& what) {
  for (const LoopResult* r : {&p.rti, &p.split}) {
    if (r->steps == 0) continue;
    const std::string which = what + (r == &p.rti ? " (rti)" : " (rti, split)");
    EXPECT_LE(r->rmse_m, std::max(1.05 * p.ipopt.rmse_m, p.ipopt.rmse_m + 0.2e-3)) << which;
    EXPECT_LE(r->path_ratio, p.ipopt.path_ratio + 0.02) << which;
  }
}

TEST(RtiClosedLoop, RobustMpcTracksTwoCircleLapsAsWellAsIpopt) {
  const ArmModel model = Sopra();
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 20;
  ExpectAsWell(RunBoth(Shipped("robust_mpc", model), model, lo, "robust_mpc circle"),
               "robust_mpc circle");
}

TEST(RtiClosedLoop, PressureMpcTracksTwoCircleLapsAsWellAsIpopt) {
  const ArmModel model = Sopra();
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 20;
  ExpectAsWell(RunBoth(Shipped("pressure_mpc", model), model, lo, "pressure_mpc circle"),
               "pressure_mpc circle");
}

TEST(RtiClosedLoop, RobustMpcTracksTheUnreachableSquareAsWellAsIpopt) {
  // The square leaves the workspace: the pressure limits are active along whole edges.
  const ArmModel model = Sopra();
  LoopOptions lo;
  lo.reference = Square();
  lo.duration_s = 20;
  ExpectAsWell(RunBoth(Shipped("robust_mpc", model), model, lo, "robust_mpc square"),
               "robust_mpc square");
}

// With ideal valves the arm follows the plan so closely that the QP's model of the tip cost
// decides: where the square leaves the workspace the Gauss-Newton model underestimates the cost's
// curvature (it drops Σ (Qe)_i ∇²E_i, large when e is), one full step overshoots, the next one
// back: jitter along the edges (on this harness plant RMSE 6.2 mm and path ratio ~1.05 against
// Ipopt's 5.46 mm and 0.997). The shipped model adds the dropped curvature's PSD part
// (tip_second_order), and one QP per step, split or not, tracks as the converged OCP does.
TEST(RtiClosedLoop, RobustMpcFollowsTheUnreachableSquaresEdgesWithIdealValvesWithoutZigZag) {
  const ArmModel model = Sopra();
  LoopOptions lo;
  lo.reference = Square();
  lo.duration_s = 20;
  MpcOptions o = Shipped("robust_mpc", model);
  EXPECT_EQ(o.sqp.rti_iterations, 1);
  EXPECT_TRUE(o.sqp.tip_second_order);
  EXPECT_TRUE(o.sqp.split);
  const Pair p = RunBoth(o, model, lo, "robust_mpc square, ideal valves", false);
  ExpectAsWell(p, "robust_mpc square, ideal valves");
  // The check has teeth: the Gauss-Newton model alone zig-zags.
  o.sqp.tip_second_order = false;
  o.solver_type = o.sqp.type = "rti";
  MpcController gauss_newton(model, o);
  LoopOptions ideal = lo;
  ideal.plant.tau_s = ideal.plant.dead_time_s = 0.0;
  const LoopResult r = RunLoop(gauss_newton, model, ideal);
  std::cout << "[rti vs ipopt] Gauss-Newton only: rmse " << r.rmse_m * 1e3 << " mm, path ratio "
            << r.path_ratio << "\n";
  EXPECT_GT(r.path_ratio, p.ipopt.path_ratio + 0.02);
}

// The obstacle penalty is not convex: one QP per step on its convexified curvature lags Ipopt
// (11.3 against 7.4 mm), five SQP iterations track as Ipopt does. Clearance: both keep the tip
// outside the sphere; sqp's margin (24.7–27 mm from the centre over 5–10 iterations) is a few mm
// less than Ipopt's 29.3 mm, which is why obstacle_mpc's shipped back-end stays ipopt.
TEST(RtiClosedLoop, ObstacleMpcWithFiveSqpIterationsTracksAsIpoptOutsideTheSphere) {
  const ArmModel model = Sopra();
  const Eigen::Vector3d sphere(0.0, 0.1, -0.26);  // on the circle, a quarter turn in
  MpcOptions o = Shipped("obstacle_mpc", model);
  o.obstacles.centers = {sphere};
  o.sqp.max_iterations = 5;
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 10;
  lo.obstacles = {sphere};
  // Ideal valves: obstacle_mpc's shipped options leave the valves out of its prediction (no
  // pressure states, input_delay_s: 0), as in closed_loop_test.
  const Pair p = RunBoth(o, model, lo, "obstacle_mpc circle", false, "sqp");
  EXPECT_GT(p.rti.min_obstacle_distance_m, 0.02);  // outside the 2 cm sphere
  EXPECT_GT(p.ipopt.min_obstacle_distance_m, 0.02);
  EXPECT_LE(p.rti.rmse_m, std::max(1.05 * p.ipopt.rmse_m, p.ipopt.rmse_m + 0.2e-3));
  EXPECT_LE(p.rti.path_ratio, p.ipopt.path_ratio + 0.02);
}

// soft_mpc: the joint set's rows are soft rows of the QP itself (exact slack), so one QP per
// step is the same problem as Ipopt's up to the tip kinematics' linearisation.
TEST(RtiClosedLoop, SoftMpcTracksTheObstacleCircleAsIpoptOutsideTheSphere) {
  const ArmModel model = Sopra();
  const Eigen::Vector3d sphere(0.0, 0.1, -0.26);
  MpcOptions o = Shipped("soft_mpc", model);
  o.obstacles.centers = {sphere};
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 20;
  lo.obstacles = {sphere};
  const Pair p = RunBoth(o, model, lo, "soft_mpc circle", false, "rti");
  const double radius = o.obstacles.radius;
  EXPECT_GT(p.rti.min_obstacle_distance_m, radius);
  EXPECT_GT(p.ipopt.min_obstacle_distance_m, radius);
  EXPECT_GE(p.rti.min_obstacle_distance_m, p.ipopt.min_obstacle_distance_m - 0.5e-3);
  EXPECT_GT(p.split.min_obstacle_distance_m, radius);
  EXPECT_GE(p.split.min_obstacle_distance_m, p.ipopt.min_obstacle_distance_m - 0.5e-3);
  ExpectAsWell(p, "soft_mpc circle");
}

TEST(RtiClosedLoop, ComputeDoesNotAllocateAfterTheFirstStep) {
  // Every MPC type with the rti back-end and both QP solvers (solver.qp): the model update,
  // discretisation, DARE, estimator, OCP build, QP and limiter reuse their buffers, with the
  // prediction and the tip offset from the filter's q too (filtered_q). Observations move along
  // a slow arc so every step poses a new problem.
  const ArmModel model = Sopra();
  for (const std::string type : {"robust_mpc", "pressure_mpc", "obstacle_mpc", "soft_mpc"})
  for (const bool split : {false, true})
  for (const std::string qp : {"riccati", "condensed"})
  for (const bool residual : {false, true})  // with the shipped learned residual in the model
  for (const bool filtered_q : {false, true}) {  // from the filter's q, the tip offset measured
    MpcOptions o = Shipped(type, model);
    o.disturbance.filtered_q = filtered_q;
    o.solver_type = "rti";
    o.sqp.split = split;
    o.sqp.qp_backend = qp;
    if (residual)
      o.residual = std::make_shared<const ResidualModel>(
          LoadResidualModel(SOFTMPC_SOURCE_DIR "/config/residuals/sopra_identified.yaml"));
    MpcController c(model, o);
    ArmData d = model.MakeData();
    Observation obs;
    obs.q = Eigen::VectorXd::Zero(model.nq());
    obs.dq = Eigen::VectorXd::Zero(model.nq());
    obs.chamber_pressures = Eigen::VectorXd::Constant(model.num_chambers(), 15000.0);
    ReferencePreview ref;
    ref.points.resize(o.horizon + 1);
    c.Reset(obs);
    long allocations = 0;
    for (int step = 0; step < 20; ++step) {
      obs.time_s = step * o.period_s;
      obs.q << 0.1 * std::sin(0.3 * step), 0.1 * std::cos(0.3 * step), 0.2, 0.05 * step;
      obs.dq.setConstant(0.01 * step);
      Kinematics(model, d, obs.q);
      obs.tip = filtered_q ? Eigen::Vector3d(d.tip) : Eigen::Vector3d::Constant(NAN);
      for (int k = 0; k <= o.horizon; ++k)
        ref.points[k] = d.tip + Eigen::Vector3d(0.002 * k, -0.001 * k, 0.0);
      const long before = testing::AllocationCount();
      c.Compute(obs, ref);
      const bool fallback = c.stats().fallback;
      c.Prepare(ref);  // between steps; with split it builds the next step
      const long after = testing::AllocationCount();
      if (step > 0) allocations += after - before;
      EXPECT_FALSE(fallback) << type << " step " << step;
      if (split) {
        EXPECT_GT(c.stats().prepare_time_s, 0) << type << " step " << step;
      }
    }
    EXPECT_EQ(allocations, 0) << type << (split ? " split " : " ") << qp
                              << (residual ? " with the residual" : "")
                              << (filtered_q ? " from the filter's q" : "");
  }
}

// The split does the unsplit step's work in two phases: when the measurement is exactly the
// state the plan predicted (x_1), the prepared model, gain and warm start are the ones Compute
// would build at it, so the feedback QP gives the unsplit step's command. One QP per step and no
// estimator (both would make the phases see different data by design: the estimator's
// correction arrives with the measurement).
TEST(RtiSplit, FeedbackAtTheMeasurementThePlanPredictedIsTheUnsplitStep) {
  const ArmModel model = Sopra();
  for (const std::string type : {"robust_mpc", "pressure_mpc", "soft_mpc"}) {
    MpcOptions o = Shipped(type, model);
    o.solver_type = "rti";
    o.sqp.rti_iterations = 1;
    o.disturbance.enabled = false;
    o.disturbance.tip_offset = false;
    if (type == "soft_mpc") o.obstacles.centers = {Eigen::Vector3d(0.0, 0.1, -0.26)};
    o.sqp.split = true;
    MpcController split(model, o);
    o.sqp.split = false;
    MpcController plain(model, o);
    ArmData d = model.MakeData();
    Observation obs;
    obs.q = (Eigen::VectorXd(4) << 0.05, -0.02, 0.1, 0.03).finished();
    obs.dq = Eigen::VectorXd::Zero(model.nq());
    obs.chamber_pressures = Eigen::VectorXd::Constant(model.num_chambers(), 15000.0);
    Kinematics(model, d, obs.q);
    ReferencePreview ref;
    for (int k = 0; k <= o.horizon; ++k)
      ref.points.push_back(d.tip + Eigen::Vector3d(0.003 * k, -0.002 * k, 0.001 * k));
    split.Reset(obs);
    plain.Reset(obs);
    for (int step = 0; step < 6; ++step) {
      obs.time_s = step * o.period_s;
      const Eigen::VectorXd a = split.Compute(obs, ref).chamber_pressures;
      const Eigen::VectorXd b = plain.Compute(obs, ref).chamber_pressures;
      ASSERT_FALSE(split.stats().fallback) << type;
      ASSERT_FALSE(plain.stats().fallback) << type;
      // The first step is unprepared in both; each later one is split's feedback phase.
      EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-6) << type << " step " << step << ": " << a.transpose()
                                                       << " vs " << b.transpose();
      // The next reference, and the measurement at the plan's x_1 (its pressures too).
      for (auto& p : ref.points) p += Eigen::Vector3d(0.003, -0.002, 0.001);
      split.Prepare(ref);
      EXPECT_GT(split.stats().prepare_time_s, 0) << type;
      const Eigen::VectorXd x1 = plain.solution().z.segment(plain.ocp().dims().x_offset(1),
                                                            plain.ocp().dims().nx);
      obs.q = x1.head(model.nq());
      obs.dq = x1.segment(model.nq(), model.nq());
      if (o.pressure_states) {
        Eigen::VectorXd p(model.num_chambers());
        PseudoToChamber(model, x1.segment(2 * model.nq(), model.nu()), p);
        obs.chamber_pressures = p;
      }
    }
  }
}

// After a fallback there is no fresh plan to prepare from: Prepare does nothing and the next
// Compute does the whole step itself (it linearises at its measurement).
TEST(RtiSplit, AfterAFallbackTheNextStepIsNotPrepared) {
  const ArmModel model = Sopra();
  MpcOptions o = Shipped("robust_mpc", model);
  o.solver_type = "rti";
  o.sqp.split = true;
  MpcController c(model, o);
  ArmData d = model.MakeData();
  Observation obs;
  obs.q = Eigen::VectorXd::Constant(model.nq(), 0.05);
  obs.dq = Eigen::VectorXd::Zero(model.nq());
  obs.chamber_pressures = Eigen::VectorXd::Constant(model.num_chambers(), 15000.0);
  Kinematics(model, d, obs.q);
  ReferencePreview ref;
  ref.points.assign(o.horizon + 1, d.tip);
  c.Reset(obs);
  c.Compute(obs, ref);
  ASSERT_FALSE(c.stats().fallback);
  c.Prepare(ref);
  EXPECT_GT(c.stats().prepare_time_s, 0);
  c.Prepare(ref);  // twice between the same steps: the second would predict two steps ahead
  EXPECT_EQ(c.stats().prepare_time_s, 0);
  obs.time_s = o.period_s;
  Observation bad = obs;
  bad.q[0] = NAN;
  c.Compute(bad, ref);
  ASSERT_TRUE(c.stats().fallback);
  c.Prepare(ref);
  EXPECT_EQ(c.stats().prepare_time_s, 0);
  obs.time_s = 2 * o.period_s;
  c.Compute(obs, ref);
  EXPECT_FALSE(c.stats().fallback);
  EXPECT_GT(c.stats().discretize_time_s, 0);  // linearised here, at the measurement
}

}  // namespace
}  // namespace softmpc
