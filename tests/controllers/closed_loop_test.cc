// Closed-loop behaviour of the controllers on the model-matched simulated arm (closed_loop.h):
// steady state, constraint satisfaction of every plan, circle tracking against the baseline,
// valve dynamics, obstacle avoidance, and the fallback path under injected faults.
#include <gtest/gtest.h>

#include <iostream>
#include <random>
#include <map>
#include <set>

#include "closed_loop.h"
#include "controllers/command_limiter.h"
#include "controllers/factory.h"
#include "controllers/mpc_controller.h"
#include "controllers/quasi_static_controller.h"
#include "model/actuation.h"
#include "model/arm_data.h"
#include "model/kinematics.h"
#include "model/statics.h"
#include "optimal_control/ipopt_solver.h"

namespace softmpc {
namespace {

using testing::Circle;
using testing::LoopOptions;
using testing::LoopResult;
using testing::RunLoop;

ArmModel Sopra() { return ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml"); }
std::string ConfigFile(const std::string& type) {
  return std::string(SOFTMPC_SOURCE_DIR) + "/config/controllers/" + type + ".yaml";
}
MpcOptions ShippedMpcOptions(const std::string& type, const ArmModel& model) {
  return LoadMpcOptions(type, model, YAML::LoadFile(ConfigFile(type)), ConfigFile(type));
}
QuasiStaticOptions ShippedQuasiStaticOptions() {
  return LoadQuasiStaticOptions(YAML::LoadFile(ConfigFile("quasi_static")), ConfigFile("quasi_static"));
}

void Report(const std::string& what, const LoopResult& r) {
  std::cout << "[metrics] " << what << ": rmse " << r.rmse_m * 1e3 << " mm, max "
            << r.max_error_m * 1e3 << " mm, final " << r.final_error_m * 1e3 << " mm";
  if (r.min_obstacle_distance_m < 1e8)
    std::cout << ", min obstacle distance " << r.min_obstacle_distance_m * 1e3 << " mm";
  std::cout << ", fallbacks " << r.fallbacks << ", solve p50 " << r.p50_solve_s() * 1e3
            << " ms, max " << r.max_solve_s() * 1e3 << " ms\n";
  ::testing::Test::RecordProperty(what + " rmse_mm", std::to_string(r.rmse_m * 1e3));
}

// Every plan of the MPC satisfies its constraints to solver tolerance.
struct PlanAudit {
  int plans = 0, violations = 0;
  double worst_rate_pa = 0, worst_hexagon_load = 0, worst_terminal_dq = 0, worst_box = 0,
         worst_dynamics = 0;
  void Check(const MpcController& c, const ArmModel& model) {
    if (c.stats().fallback) return;
    ++plans;
    const Ocp& ocp = c.ocp();
    const OcpDims& d = ocp.dims();
    const Eigen::VectorXd& z = c.solution().z;
    const auto& o = c.options().constraints;
    const double du = o.du_max_pa;
    const double rate_tol = 1e-6 * du;  // solver tolerance, relative
    Eigen::VectorXd prev = ocp.u_prev;
    for (int k = 0; k < d.horizon; ++k) {
      const Eigen::VectorXd u = z.segment(d.u_offset(k), d.nu);
      const double rate = (u - prev).cwiseAbs().maxCoeff() - du;
      worst_rate_pa = std::max(worst_rate_pa, rate);
      if (rate > rate_tol) ++violations;
      const int np = o.pressure_steps == "all" ? d.horizon : (d.horizon + 3) / 4;
      if (k < np) {
        const double load = HexagonLoad(model, u);
        worst_hexagon_load = std::max(worst_hexagon_load, load);
        if (load > 1 + 1e-6) ++violations;
      }
      prev = u;
    }
    const double dqN = z.segment(d.x_offset(d.horizon) + d.nq, d.nq).cwiseAbs().maxCoeff();
    worst_terminal_dq = std::max(worst_terminal_dq, dqN);
    if (dqN > 1e-8) ++violations;
    const Eigen::VectorXd dx = z.head(d.nx) - c.measured_state();
    for (int i = 0; i < 2 * d.nq; ++i) {
      const double box = i < d.nq ? o.initial_box_q[i] : o.initial_box_dq[i - d.nq];
      const double excess = std::abs(dx[i]) - box;
      worst_box = std::max(worst_box, excess);
      if (excess > 1e-8) ++violations;
    }
    const auto& lm = c.prediction_model();  // with the disturbance estimate held
    for (int k = 0; k < d.horizon; ++k) {
      const Eigen::VectorXd r = z.segment(d.x_offset(k + 1), d.nx) -
                                lm.Ad * z.segment(d.x_offset(k), d.nx) -
                                lm.Bd * z.segment(d.u_offset(k), d.nu) - lm.wd;
      worst_dynamics = std::max(worst_dynamics, r.cwiseAbs().maxCoeff());
      if (r.cwiseAbs().maxCoeff() > 1e-6) ++violations;  // Ipopt tol 1e-6
    }
  }
  void Print() const {
    std::cout << "[audit] plans " << plans << ", violations " << violations << ", worst rate excess "
              << worst_rate_pa << " Pa, hexagon load " << worst_hexagon_load << ", |dq_N| "
              << worst_terminal_dq << ", box excess " << worst_box << ", dynamics residual "
              << worst_dynamics << "\n";
  }
};

TEST(ClosedLoopTest, RobustMpcHoldsStaticTargetAndEveryPlanRespectsItsConstraints) {
  const ArmModel model = Sopra();
  // The test plant's valves are ideal, and the controller is told so (the shipped default
  // models the arm file's valves as a dead time; the audit below checks the undelayed dynamics).
  MpcOptions o = ShippedMpcOptions("robust_mpc", model);
  o.input_delay_s = 0;
  MpcController c(model, o);
  const Eigen::Vector3d target(0.06, 0.03, -0.275);
  // The target is reachable: its static pressure lies inside the hexagons.
  {
    ArmData data = model.MakeData();
    Eigen::VectorXd q = Eigen::VectorXd::Zero(model.nq()), u(model.nu());
    ASSERT_TRUE(SolveIk(model, data, target, IkOptions{}, q).converged);
    StaticPseudoPressure(model, data, q, u);
    ASSERT_LT(HexagonLoad(model, u), 0.9);
  }
  PlanAudit audit;
  LoopOptions lo;
  lo.reference = [&](double) { return target; };
  lo.start_on_reference = false;  // from the straight arm: a step of 4 cm
  lo.duration_s = 5;
  lo.metrics_from_s = 4;
  lo.du_max_pa = c.options().constraints.du_max_pa;
  lo.check = [&](int, const Controller&, const Observation&, const Command&) {
    audit.Check(c, model);
  };
  const LoopResult r = RunLoop(c, model, lo);
  Report("robust_mpc static target", r);
  audit.Print();
  EXPECT_LT(r.max_error_m, 2e-3);  // steady state over the last second
  EXPECT_LT(r.final_error_m, 2e-3);
  EXPECT_EQ(r.inadmissible_commands, 0);
  EXPECT_EQ(r.fallbacks, 0);
  EXPECT_EQ(audit.plans, r.steps);
  EXPECT_EQ(audit.violations, 0);
  EXPECT_TRUE(c.dare_result().ok());
  EXPECT_LT(c.dare_result().relative_residual, 1e-9);
}

// The underactuated arm (2 PCC sections per segment: 8 curvature coordinates, 4
// pseudo-pressures): the robust MPC predicting with that model holds a static target on the
// CvodePlant of the same arm, which it sees only through the segment-end frames (the estimator
// fits each segment's two sections to its end pose), every plan inside its constraints.
TEST(ClosedLoopTest, RobustMpcWithTheUnderactuatedModelHoldsAStaticTargetFromTheFrames) {
  ASSERT_TRUE(testing::HaveCvodePlant());
  const ArmModel model =
      ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra_underactuated.yaml");
  ASSERT_EQ(model.nq(), 8);
  ASSERT_EQ(model.nu(), 4);
  MpcOptions o = DefaultMpcOptions("robust_mpc", model);
  o.input_delay_s = 0;
  MpcController c(model, o);
  const Eigen::Vector3d target(0.06, 0.03, -0.275);
  PlanAudit audit;
  LoopOptions lo;
  lo.reference = [&](double) { return target; };
  lo.start_on_reference = false;  // from the straight arm: a step of 4 cm
  lo.duration_s = 5;
  lo.metrics_from_s = 4;
  lo.estimator = true;
  lo.du_max_pa = c.options().constraints.du_max_pa;
  lo.check = [&](int, const Controller&, const Observation&, const Command&) {
    audit.Check(c, model);
  };
  const LoopResult r = RunLoop(c, model, lo);
  Report("robust_mpc underactuated static target", r);
  audit.Print();
  EXPECT_LT(r.max_error_m, 2e-3);
  EXPECT_LT(r.final_error_m, 2e-3);
  EXPECT_EQ(r.inadmissible_commands, 0);
  EXPECT_EQ(r.fallbacks, 0);
  EXPECT_EQ(audit.violations, 0);
}

// The tube law as documented: u = u₀ + sat(K (x_meas − x₀)), read off one step's solution, its
// DARE gain and its measured state, then through the rate limiter from the previous command;
// once with the correction inside max_correction_pa and once saturated by it.
TEST(ClosedLoopTest, TubeLawIsTheNominalInputPlusTheSaturatedCorrection) {
  const ArmModel model = Sopra();
  ArmData data = model.MakeData();
  Eigen::VectorXd q(4), u_static(4), p(6);
  q << 0.3, -0.1, 0.25, 0.15;
  StaticPseudoPressure(model, data, q, u_static);
  PseudoToChamber(model, u_static, p);
  Kinematics(model, data, q);
  Observation obs;
  obs.q = q;
  obs.dq = Eigen::Vector4d(0.08, -0.05, 0.12, -0.04);  // moving: x₀ may differ from x_meas
  obs.chamber_pressures = p;
  ReferencePreview ref;
  for (double max_correction : {1e6, 2.0}) {
    SCOPED_TRACE(max_correction);
    MpcOptions o = ShippedMpcOptions("robust_mpc", model);
    o.input_delay_s = 0;
    o.disturbance.enabled = false;
    o.tube.max_correction_pa = max_correction;
    MpcController c(model, o);
    ref.points.assign(o.horizon + 1, data.tip);
    c.Reset(obs);
    const Command cmd = c.Compute(obs, ref);
    ASSERT_FALSE(c.stats().fallback);
    const OcpDims& dims = c.ocp().dims();
    const Eigen::VectorXd u0 = c.solution().z.segment(dims.u_offset(0), dims.nu);
    const Eigen::VectorXd x0 = c.solution().z.head(dims.nx);
    const Eigen::VectorXd correction = c.tube_gain() * (c.measured_state() - x0);
    ASSERT_GT(c.tube_gain().norm(), 0);
    // About 20 Pa here: far above the comparison tolerance (1e-9 of 30 kPa).
    ASSERT_GT(correction.cwiseAbs().maxCoeff(), 5.0) << "the case must move the command";
    Eigen::VectorXd expected =
        u0 + correction.cwiseMax(-max_correction).cwiseMin(max_correction);
    const CommandLimiter limiter(model, o.constraints.du_max_pa, 0.0);
    Eigen::VectorXd u_prev(4);
    ChamberToPseudo(model, p, u_prev);
    limiter.Apply(u_prev, expected);
    EXPECT_LT((cmd.pseudo_pressures - expected).norm(), 1e-9 * expected.norm());
  }
}

// model_actuation_scale s predicts with the arm whose actuation gains are s times the given ones
// (the lab's code, s = 0.01): every command equals that of an MPC given that arm, bit for bit,
// and differs from the unscaled MPC's.
TEST(ClosedLoopTest, ModelActuationScaleIsTheArmWithItsGainsScaled) {
  const ArmModel model = Sopra();
  ArmParams weak = model.params();
  for (SegmentParams& seg : weak.segments) seg.actuation_gain_nm_per_pa *= 0.7;
  const ArmModel weak_model = ArmModel::FromParams(weak);
  MpcOptions o = ShippedMpcOptions("robust_mpc", model);
  o.disturbance.enabled = false;
  MpcOptions scaled = o;
  scaled.model_actuation_scale = 0.7;
  MpcController a(model, scaled), b(weak_model, o), plain(model, o);
  ArmData data = model.MakeData();
  Observation obs;
  obs.q = Eigen::Vector4d(0.3, -0.1, 0.25, 0.15);
  obs.dq = Eigen::Vector4d(0.08, -0.05, 0.12, -0.04);
  obs.chamber_pressures = Eigen::VectorXd::Constant(6, 8000.0);
  a.Reset(obs);
  b.Reset(obs);
  plain.Reset(obs);
  double largest_change = 0;
  for (int step = 0; step < 6; ++step) {
    obs.time_s = step * o.period_s;
    obs.q += Eigen::Vector4d(0.01, 0.02, -0.01, 0.015);
    Kinematics(model, data, obs.q);
    ReferencePreview ref;
    ref.points.assign(o.horizon + 1, data.tip + Eigen::Vector3d(0.01, -0.005, 0.002));
    const Command ca = a.Compute(obs, ref), cb = b.Compute(obs, ref), cp = plain.Compute(obs, ref);
    ASSERT_FALSE(a.stats().fallback);
    ASSERT_FALSE(plain.stats().fallback);
    EXPECT_EQ(ca.chamber_pressures, cb.chamber_pressures) << step;
    largest_change = std::max(largest_change,
                              (ca.chamber_pressures - cp.chamber_pressures).cwiseAbs().maxCoeff());
    obs.chamber_pressures = ca.chamber_pressures;
  }
  EXPECT_GT(largest_change, 100.0);  // Pa: the scale reaches the commands
  MpcOptions bad = o;
  bad.model_actuation_scale = 0;
  std::string why;
  EXPECT_FALSE(bad.IsValid(model, &why));
  EXPECT_NE(why.find("model_actuation_scale"), std::string::npos) << why;
}

// constraints.rate_from nominal (the lab's robust MPC): u_0's Δu bound is taken from the last
// plan's nominal first input, and the tube correction is added after it; the command sent then
// moves by more than Δu (up to Δu + 2 × the correction limit, which the limiter holds), where
// with rate_from applied (the default) every command sent is within Δu of the one before.
TEST(ClosedLoopTest, RateFromNominalBoundsThePlanAndAddsTheCorrectionAfterIt) {
  const ArmModel model = Sopra();
  MpcOptions o = ShippedMpcOptions("robust_mpc", model);
  o.disturbance.enabled = false;
  o.constraints.du_max_pa = 800;
  o.tube.max_correction_pa = 1000;
  o.tube.lag_check.enabled = false;
  o.tube.weight_q = 1e5;  // a strong tube gain: the corrections reach their limit
  // The lab's steps: the box and the rate limit on the first step only (a plan that can always
  // reach q̇_N = 0 from a noisy start).
  o.constraints.pressure_limits = "box";
  o.constraints.pressure_steps = "quarter_floor";
  o.constraints.rate_steps = "pressure_steps";
  MpcOptions lab = o;
  lab.constraints.rate_from = "nominal";
  ASSERT_TRUE(lab.IsValid(model, nullptr));
  auto run = [&](const MpcOptions& opts, double* most_sent, double* most_nominal,
                 double* most_off_nominal, double* most_correction) {
    MpcController mpc(model, opts);
    ArmData data = model.MakeData();
    std::mt19937 rng(7);
    std::normal_distribution<double> noise(0.0, 1.0);
    Observation obs;
    obs.q = Eigen::Vector4d(0.3, -0.1, 0.25, 0.15);
    obs.dq.setZero(4);
    obs.chamber_pressures = Eigen::VectorXd::Constant(6, 8000.0);
    mpc.Reset(obs);
    Eigen::VectorXd sent_before = mpc.nominal_input(), nominal_before;
    *most_sent = *most_nominal = *most_off_nominal = *most_correction = 0;
    for (int step = 0; step < 30; ++step) {
      obs.time_s = step * opts.period_s;
      for (int i = 0; i < 4; ++i) {  // a noisy state: the tube corrects it
        obs.q[i] += 0.004 + 0.01 * noise(rng);
        obs.dq[i] = 0.3 * noise(rng);
      }
      Kinematics(model, data, obs.q);
      ReferencePreview ref;
      ref.points.assign(opts.horizon + 1, data.tip + Eigen::Vector3d(0.03, -0.02, 0.0));
      const Command& c = mpc.Compute(obs, ref);
      ASSERT_FALSE(mpc.stats().fallback) << step << " " << ToString(mpc.stats().status);
      const Eigen::VectorXd sent = c.pseudo_pressures, nominal = mpc.nominal_input();
      if (step > 0) {
        *most_sent = std::max(*most_sent, (sent - sent_before).cwiseAbs().maxCoeff());
        *most_nominal = std::max(*most_nominal, (nominal - nominal_before).cwiseAbs().maxCoeff());
        *most_off_nominal = std::max(*most_off_nominal, (nominal - sent_before).cwiseAbs().maxCoeff());
      }
      *most_correction = std::max(*most_correction, (sent - nominal).cwiseAbs().maxCoeff());
      sent_before = sent;
      nominal_before = nominal;
      obs.chamber_pressures = c.chamber_pressures;
    }
  };
  double sent, nominal, off, correction;
  run(lab, &sent, &nominal, &off, &correction);
  EXPECT_LE(nominal, 800 + 1e-3);     // the plan's first input within Δu of the last one's
  EXPECT_GT(off, 800 + 1.0);          // not of the command sent
  EXPECT_GT(correction, 500.0);       // the corrections are large ...
  EXPECT_LE(correction, 1000 + 1e-6);  // ... and within their limit
  EXPECT_GT(sent, 800 + 1.0);         // so the command sent moves by more than Δu
  EXPECT_LE(sent, 800 + 2 * 1000 + 1e-6);
  run(o, &sent, &nominal, &off, &correction);
  EXPECT_LE(sent, 800 + 1e-6);        // the default: the command sent within Δu
  EXPECT_LE(off, 800 + 1e-3);         // and the plan's first input within Δu of it
  EXPECT_GT(correction, 500.0);
  MpcOptions bad = o;
  bad.constraints.rate_from = "plan";
  std::string why;
  EXPECT_FALSE(bad.IsValid(model, &why));
  EXPECT_NE(why.find("rate_from"), std::string::npos) << why;
}

TEST(ClosedLoopTest, RobustMpcTracksTheCircleBetterThanQuasiStatic) {
  const ArmModel model = Sopra();
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 10;  // one turn
  // Ideal valves in the plant, and the controller told so (no modelled dead time).
  MpcOptions o = ShippedMpcOptions("robust_mpc", model);
  o.input_delay_s = 0;
  MpcController mpc(model, o);
  lo.du_max_pa = mpc.options().constraints.du_max_pa;
  const LoopResult rm = RunLoop(mpc, model, lo);
  Report("robust_mpc circle", rm);
  QuasiStaticController qs(model, ShippedQuasiStaticOptions());
  lo.du_max_pa = ShippedQuasiStaticOptions().du_max_pa;
  const LoopResult rq = RunLoop(qs, model, lo);
  Report("quasi_static circle", rq);
  // The paper's formulation (no disturbance estimate, g frozen at the measurement, no
  // initial-state term) as well.
  MpcOptions paper = o;
  paper.disturbance.enabled = false;
  paper.linearize_gravity = false;
  paper.weights.initial_q = paper.weights.initial_dq = 0;
  MpcController mpc_paper(model, paper);
  lo.du_max_pa = paper.constraints.du_max_pa;
  const LoopResult rpaper = RunLoop(mpc_paper, model, lo);
  Report("robust_mpc (paper formulation) circle", rpaper);
  EXPECT_LT(rm.rmse_m, rq.rmse_m);
  EXPECT_LT(rpaper.rmse_m, rq.rmse_m);
  EXPECT_LT(rm.rmse_m, 2e-3);
  EXPECT_EQ(rpaper.inadmissible_commands, 0);
  EXPECT_EQ(rm.inadmissible_commands, 0);
  EXPECT_EQ(rq.inadmissible_commands, 0);
  EXPECT_EQ(rm.fallbacks, 0);
}

TEST(ClosedLoopTest, PressureStateMpcBeatsRobustMpcWithRealValveDynamics) {
  const ArmModel model = Sopra();
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 10;
  lo.plant.tau_s = 0.06;
  lo.plant.dead_time_s = 0.04;
  MpcController robust(model, ShippedMpcOptions("robust_mpc", model));
  lo.du_max_pa = robust.options().constraints.du_max_pa;
  const LoopResult rr = RunLoop(robust, model, lo);
  Report("robust_mpc circle, valves", rr);
  MpcController pressure(model, ShippedMpcOptions("pressure_mpc", model));
  const LoopResult rp = RunLoop(pressure, model, lo);
  Report("pressure_mpc circle, valves", rp);
  EXPECT_LT(rp.rmse_m, rr.rmse_m);
  EXPECT_EQ(rp.inadmissible_commands, 0);
  EXPECT_EQ(rr.inadmissible_commands, 0);
}

// At 30 Hz a 0.05 s dead time is one whole period plus half of one: the whole-step part enters
// through the commands already sent, the half through the split hold (B_1 u_{k−2} for r, then
// B_d u_{k−1}). The same pressure_mpc with the delay rounded to whole periods either way (which
// drops the split) tracks worse: the split itself is what the exact delay buys.
TEST(ClosedLoopTest, PressureStateMpcModelsADeadTimeLongerThanAPeriod) {
  const ArmModel model = Sopra();
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 5;
  lo.metrics_from_s = 1;
  lo.plant.tau_s = 0.06;
  lo.plant.dead_time_s = 0.05;
  const double T = 1.0 / 30;
  auto run = [&](double delay_s) {
    MpcOptions po = ShippedMpcOptions("pressure_mpc", model);
    po.period_s = T;
    po.horizon = 14;  // the same 0.47 s preview
    po.input_delay_s = delay_s;
    po.disturbance.enabled = false;  // the delay model alone, nothing to absorb its error
    MpcController pressure(model, po);
    lo.du_max_pa = po.constraints.du_max_pa;
    const LoopResult r = RunLoop(pressure, model, lo);
    EXPECT_EQ(r.fallbacks, 0) << delay_s;
    EXPECT_EQ(r.inadmissible_commands, 0) << delay_s;
    return r;
  };
  const LoopResult exact = run(0.05), one = run(T), two = run(2 * T);
  Report("pressure_mpc 30 Hz circle, dead time 0.05 s modelled", exact);
  Report("pressure_mpc 30 Hz circle, modelled as 1 period", one);
  Report("pressure_mpc 30 Hz circle, modelled as 2 periods", two);
  EXPECT_LT(exact.rmse_m, 0.5e-3);  // measured 0.26 mm (rounded: 0.53 and 0.64 mm)
  EXPECT_LT(exact.rmse_m, one.rmse_m);
  EXPECT_LT(exact.rmse_m, two.rmse_m);
}

TEST(ClosedLoopTest, PenalisedMpcKeepsTheTipOutOfAnObstacleThePlainMpcHits) {
  const ArmModel model = Sopra();
  const Eigen::Vector3d sphere(0.0, 0.1, -0.26);  // on the circle, a quarter turn in
  const double radius = 0.02;
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 5;  // half a turn passes the obstacle
  lo.obstacles = {sphere};
  MpcController plain(model, ShippedMpcOptions("robust_mpc", model));
  lo.du_max_pa = plain.options().constraints.du_max_pa;
  const LoopResult rp = RunLoop(plain, model, lo);
  Report("robust_mpc circle, obstacle", rp);
  MpcOptions oo = ShippedMpcOptions("obstacle_mpc", model);
  oo.obstacles.centers = {sphere};
  MpcController penalised(model, oo);
  const LoopResult ro = RunLoop(penalised, model, lo);
  Report("obstacle_mpc circle, obstacle", ro);
  EXPECT_LT(rp.min_obstacle_distance_m, radius);
  EXPECT_GT(ro.min_obstacle_distance_m, radius);
  EXPECT_EQ(ro.inadmissible_commands, 0);
  // Obstacles given at run time: built without any, told of the sphere after 0.2 s
  // (set_obstacles), the same controller keeps out of it.
  MpcOptions none = oo;
  none.obstacles.centers.clear();
  MpcController late(model, none);
  LoopOptions ll = lo;
  ll.check = [&](int k, const Controller&, const Observation&, const Command&) {
    if (k == 3) late.set_obstacles({sphere});
  };
  const LoopResult rl = RunLoop(late, model, ll);
  Report("obstacle_mpc circle, obstacle set at run time", rl);
  EXPECT_GT(rl.min_obstacle_distance_m, radius);
  EXPECT_EQ(rl.inadmissible_commands, 0);
}

// The detour (controllers/reference_detour.h) at the cause of the penalised MPC's zig-zag: with
// the paper's penalty alone (L = 5, no detour) the tip waits in front of the sphere while the
// reference runs through it and then swings around it; with the detour leading the tracking cost
// around the sphere the tip's path is shorter and smooth, and still clear of the sphere.
TEST(ClosedLoopTest, PenalisedMpcWithTheDetourGoesAroundTheObstacleWithoutWaitingAndSwinging) {
  const ArmModel model = Sopra();
  const Eigen::Vector3d sphere(-0.0707106781, 0.0707106781, -0.26);  // on the circle at 135°
  const double radius = 0.02;
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 7;  // past the sphere (at 3.75 s) and back onto the circle
  lo.metrics_from_s = 1;
  lo.obstacles = {sphere};
  auto run = [&](bool detour, double weight) {
    MpcOptions o = ShippedMpcOptions("obstacle_mpc", model);
    o.obstacles.centers = {sphere};
    o.obstacles.radius = radius;
    o.obstacles.detour = detour;
    o.obstacles.weight = weight;
    MpcController c(model, o);
    lo.du_max_pa = c.options().constraints.du_max_pa;
    return RunLoop(c, model, lo);
  };
  const LoopResult paper = run(false, 5.0), detour = run(true, 1.0);
  Report("obstacle_mpc, the paper's penalty alone", paper);
  Report("obstacle_mpc with the detour", detour);
  // The swing: the longest tip move in one control period.
  auto longest_step = [](const LoopResult& r) {
    double m = 0;
    for (std::size_t i = 1; i < r.tips.size(); ++i) m = std::max(m, (r.tips[i] - r.tips[i - 1]).norm());
    return m;
  };
  std::cout << "[metrics] path ratio: penalty alone " << paper.path_ratio << ", detour "
            << detour.path_ratio << "; longest step per period " << longest_step(paper) * 1e3
            << " / " << longest_step(detour) * 1e3 << " mm\n";
  EXPECT_GT(detour.min_obstacle_distance_m, radius);
  EXPECT_EQ(detour.inadmissible_commands, 0);
  EXPECT_LT(longest_step(detour), longest_step(paper));
}

TEST(ClosedLoopTest, SoftMpcOnTheOfflineJointSetKeepsTheTipOutOfAnObstacleThePlainMpcHits) {
  const ArmModel model = Sopra();
  const Eigen::Vector3d sphere(0.0, 0.1, -0.26);  // on the circle, a quarter turn in
  const double radius = 0.025;
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 5;  // half a turn passes the obstacle
  lo.obstacles = {sphere};
  MpcController plain(model, ShippedMpcOptions("robust_mpc", model));
  lo.du_max_pa = plain.options().constraints.du_max_pa;
  const LoopResult rp = RunLoop(plain, model, lo);
  Report("robust_mpc circle, obstacle r = 25 mm", rp);
  MpcOptions so = ShippedMpcOptions("soft_mpc", model);
  so.obstacles.centers = {sphere};
  so.obstacles.radius = radius;
  for (int i = 0; i < 36; ++i) so.soft.targets.push_back(lo.reference(i * 10.0 / 36));
  MpcController soft(model, so);
  std::cout << soft.joint_set().Report() << "\n";
  ASSERT_EQ(soft.joint_set().status, JointSetStatus::kFound);
  int outside_set = 0;
  lo.check = [&](int, const Controller&, const Observation& obs, const Command&) {
    outside_set += !soft.joint_set().Contains(obs.q, 0.025);
  };
  const LoopResult rs = RunLoop(soft, model, lo);
  Report("soft_mpc circle, obstacle r = 25 mm", rs);
  EXPECT_LT(rp.min_obstacle_distance_m, radius);
  EXPECT_GT(rs.min_obstacle_distance_m, radius);
  EXPECT_EQ(rs.inadmissible_commands, 0);
  EXPECT_EQ(rs.fallbacks, 0);
  // The soft constraint holds to 0.025 rad (with the offset-free defaults one sample exceeds
  // 0.02 rad by less than 5 mrad; it is a penalty, not a hard constraint).
  EXPECT_EQ(outside_set, 0);
  // Away from the obstacle it still tracks: the tip reaches the far side of the circle.
  EXPECT_LT((rs.tips.back() - lo.reference(lo.duration_s)).norm(), 0.02);
  // The set given at run time: a soft_mpc built without obstacles (no set) is handed the same
  // set after 0.2 s (set_joint_set) and keeps out of the sphere as well.
  MpcOptions bare = so;
  bare.obstacles.centers.clear();
  MpcController late(model, bare);
  EXPECT_NE(late.joint_set().status, JointSetStatus::kFound);
  const JointSet set = soft.joint_set();
  LoopOptions ll = lo;
  ll.check = [&](int k, const Controller&, const Observation&, const Command&) {
    if (k == 3) late.set_joint_set(set);
  };
  const LoopResult rl = RunLoop(late, model, ll);
  Report("soft_mpc circle, joint set given at run time", rl);
  EXPECT_GT(rl.min_obstacle_distance_m, radius);
  EXPECT_EQ(rl.inadmissible_commands, 0);
}

// A back-end that misbehaves on chosen calls and otherwise delegates to Ipopt.
class FaultySolver : public OcpSolver {
 public:
  enum class Fault { kNone, kFailNaN, kCappedInfeasible, kSolvedNaN, kSolvedGarbage };
  explicit FaultySolver(std::map<int, Fault> faults) : faults_(std::move(faults)) {}
  SolveStatus Solve(Ocp& ocp, OcpSolution* s) override {
    const int call = calls_++;
    const auto it = faults_.find(call);
    const Fault f = it == faults_.end() ? Fault::kNone : it->second;
    if (f == Fault::kNone) return ipopt_.Solve(ocp, s);
    s->z.setConstant(ocp.dims().num_vars(), std::nan(""));
    if (f == Fault::kCappedInfeasible || f == Fault::kSolvedGarbage) s->z.setConstant(1e7);
    s->status = f == Fault::kFailNaN ? SolveStatus::kNumericalFailure
              : f == Fault::kCappedInfeasible ? SolveStatus::kIterationLimit
                                              : SolveStatus::kSolved;
    return s->status;
  }
  std::string name() const override { return "faulty"; }

 private:
  std::map<int, Fault> faults_;
  IpoptSolver ipopt_;
  int calls_ = 0;
};

// Records what each solve started from and what it returned.
class RecordingSolver : public OcpSolver {
 public:
  SolveStatus Solve(Ocp& ocp, OcpSolution* s) override {
    starts.push_back(s->z);
    const SolveStatus status = ipopt_.Solve(ocp, s);
    results.push_back(s->z);
    return status;
  }
  std::string name() const override { return "recording"; }
  std::vector<Eigen::VectorXd> starts, results;

 private:
  IpoptSolver ipopt_;
};

// The warm start is the previous solution shifted by one step: states x_{j+1} → x_j with x_0 the
// new measurement and x_N repeated, inputs u_{j+1} → u_j with u_{N−1} repeated.
TEST(ClosedLoopTest, WarmStartIsThePreviousSolutionShiftedByOneStep) {
  const ArmModel model = Sopra();
  MpcOptions o = ShippedMpcOptions("robust_mpc", model);
  o.input_delay_s = 0;
  MpcController c(model, o);
  auto solver = std::make_unique<RecordingSolver>();
  RecordingSolver* rec = solver.get();
  c.set_solver(std::move(solver));
  const OcpDims& dims = c.ocp().dims();
  const int N = dims.horizon, nx = dims.nx, nu = dims.nu;
  std::vector<Eigen::VectorXd> measured;
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 1;
  lo.du_max_pa = o.constraints.du_max_pa;
  lo.check = [&](int, const Controller& ctl, const Observation&, const Command&) {
    EXPECT_FALSE(ctl.stats().fallback);
    measured.push_back(c.measured_state());
  };
  RunLoop(c, model, lo);
  ASSERT_GE(rec->starts.size(), 10u);
  ASSERT_EQ(rec->starts.size(), measured.size());
  for (std::size_t k = 1; k < rec->starts.size(); ++k) {
    const Eigen::VectorXd &start = rec->starts[k], &prev = rec->results[k - 1];
    ASSERT_EQ(start.size(), dims.num_vars());
    EXPECT_EQ(start.head(nx), measured[k]) << k;
    for (int j = 1; j < N; ++j)
      EXPECT_EQ(start.segment(dims.x_offset(j), nx), prev.segment(dims.x_offset(j + 1), nx)) << k;
    EXPECT_EQ(start.segment(dims.x_offset(N), nx), prev.segment(dims.x_offset(N), nx)) << k;
    for (int j = 0; j + 1 < N; ++j)
      EXPECT_EQ(start.segment(dims.u_offset(j), nu), prev.segment(dims.u_offset(j + 1), nu)) << k;
    EXPECT_EQ(start.segment(dims.u_offset(N - 1), nu), prev.segment(dims.u_offset(N - 1), nu)) << k;
  }
}

// solver.initial_guess: "zero_input" starts every solve as the lab's code did (states at the
// measurement, inputs 0), "cold" with the inputs at the last command; neither shifts the plan. A
// solver run to convergence reaches the same plan from either start as from the shifted one.
TEST(ClosedLoopTest, ColdInitialGuessesStartEverySolveAtTheMeasurement) {
  const ArmModel model = Sopra();
  std::map<std::string, std::vector<Eigen::VectorXd>> first_inputs;
  for (const std::string guess : {"shifted", "cold", "zero_input"}) {
    MpcOptions o = ShippedMpcOptions("robust_mpc", model);
    o.input_delay_s = 0;
    o.initial_guess = guess;
    o.solver.tol = 1e-10;
    o.solver.acceptable_tol = 1e-10;
    MpcController c(model, o);
    auto solver = std::make_unique<RecordingSolver>();
    RecordingSolver* rec = solver.get();
    c.set_solver(std::move(solver));
    const OcpDims& dims = c.ocp().dims();
    const int N = dims.horizon, nx = dims.nx, nu = dims.nu;
    std::vector<Eigen::VectorXd> measured;
    LoopOptions lo;
    lo.reference = Circle(10.0);
    lo.duration_s = 1;
    lo.du_max_pa = o.constraints.du_max_pa;
    lo.check = [&](int, const Controller& ctl, const Observation&, const Command&) {
      EXPECT_FALSE(ctl.stats().fallback) << guess;
      measured.push_back(c.measured_state());
    };
    RunLoop(c, model, lo);
    ASSERT_GE(rec->starts.size(), 10u);
    for (std::size_t k = 1; k < rec->starts.size(); ++k) {
      const Eigen::VectorXd& start = rec->starts[k];
      first_inputs[guess].push_back(rec->results[k].segment(dims.u_offset(0), nu));
      if (guess == "shifted") continue;
      for (int j = 0; j <= N; ++j)
        EXPECT_EQ(start.segment(dims.x_offset(j), nx), measured[k]) << guess << " " << k << " " << j;
      for (int j = 0; j < N; ++j) {
        const Eigen::VectorXd u = start.segment(dims.u_offset(j), nu);
        if (guess == "zero_input") {
          EXPECT_TRUE(u.isZero(0.0)) << k << " " << j;
        } else {
          EXPECT_EQ(u, start.segment(dims.u_offset(0), nu)) << k << " " << j;
          EXPECT_GT(u.norm(), 100.0) << "the last command, not 0: " << k;
        }
      }
    }
  }
  for (const std::string guess : {"cold", "zero_input"}) {
    ASSERT_EQ(first_inputs[guess].size(), first_inputs["shifted"].size());
    for (std::size_t k = 0; k < first_inputs[guess].size(); ++k)
      EXPECT_LT((first_inputs[guess][k] - first_inputs["shifted"][k]).cwiseAbs().maxCoeff(), 5.0)
          << guess << " step " << k << ": a converged plan does not depend on its start (Pa; the "
          << "loops drift apart by the solver's tolerance, about 1 Pa in 1 s)";
  }
}

TEST(ClosedLoopTest, InjectedSolverFailuresAndBadObservationsKeepCommandsSafe) {
  const ArmModel model = Sopra();
  for (const std::string policy : {"plan", "hold"}) {
    SCOPED_TRACE(policy);
    MpcOptions o = ShippedMpcOptions("robust_mpc", model);
    o.fallback = policy;
    o.input_delay_s = 0;  // the test plant's valves are ideal: the controller is told so
    MpcController c(model, o);
    using F = FaultySolver::Fault;
    // Solver calls (not steps): observation faults skip the solver.
    c.set_solver(std::make_unique<FaultySolver>(std::map<int, F>{
        {5, F::kFailNaN}, {6, F::kFailNaN}, {12, F::kCappedInfeasible}, {18, F::kSolvedNaN},
        {24, F::kSolvedGarbage}, {30, F::kFailNaN}}));
    const std::set<int> bad_obs = {40, 41, 50, 55, 60};
    LoopOptions lo;
    lo.reference = Circle(10.0);
    lo.duration_s = 5;
    lo.du_max_pa = o.constraints.du_max_pa;
    double last_time = 0;
    lo.corrupt = [&](int k, Observation* obs) {
      if (k == 40) obs->q[1] = std::nan("");
      if (k == 41) obs->dq.setConstant(std::numeric_limits<double>::infinity());
      if (k == 50) obs->q.resize(2);  // wrong size
      if (k == 55) obs->time_s = last_time;  // stale: no new sample
      if (k == 60) obs->time_s = std::nan("");
      last_time = obs->time_s;
    };
    int fallback_steps = 0, hold_mismatch = 0, obs_fallback_mismatch = 0, plan_mismatch = 0;
    int plan_fallbacks = 0;
    Eigen::VectorXd previous;
    // `plan`: the j-th fallback after an accepted plan sends that plan's input j (through the
    // same limiter, from the previous command), not the held command nor a neighbouring input.
    const CommandLimiter limiter(model, o.constraints.du_max_pa, 0.0);
    const OcpDims& dims = c.ocp().dims();
    Eigen::MatrixXd plan(dims.nu, dims.horizon);
    int since_plan = -1;
    lo.check = [&](int k, const Controller& ctl, const Observation&, const Command& cmd) {
      const bool fb = ctl.stats().fallback;
      if (fb) ++fallback_steps;
      if (bad_obs.count(k) && !(fb && ctl.stats().status == SolveStatus::kInvalidInput))
        ++obs_fallback_mismatch;
      if (policy == "hold" && fb && previous.size() && cmd.pseudo_pressures != previous)
        ++hold_mismatch;
      if (!fb) {
        for (int j = 0; j < dims.horizon; ++j)
          plan.col(j) = c.solution().z.segment(dims.u_offset(j), dims.nu);
        since_plan = 0;
      } else if (policy == "plan" && since_plan >= 0 && ++since_plan < dims.horizon) {
        Eigen::VectorXd expected = plan.col(since_plan);
        limiter.Apply(previous, expected);
        ++plan_fallbacks;
        if (!cmd.pseudo_pressures.isApprox(expected, 1e-12)) ++plan_mismatch;
        // The plan's inputs differ from step to step: the check can tell them apart.
        if (plan.col(since_plan).isApprox(plan.col(since_plan - 1), 1e-9)) ++plan_mismatch;
      }
      previous = cmd.pseudo_pressures;
    };
    const LoopResult r = RunLoop(c, model, lo);
    Report("robust_mpc faults (" + policy + ")", r);
    EXPECT_EQ(r.inadmissible_commands, 0);
    EXPECT_EQ(r.fallbacks, 6 + static_cast<long>(bad_obs.size()));
    EXPECT_EQ(fallback_steps, r.fallbacks);
    EXPECT_EQ(obs_fallback_mismatch, 0);
    EXPECT_EQ(hold_mismatch, 0);
    EXPECT_EQ(plan_mismatch, 0);
    if (policy == "plan") {
      EXPECT_GE(plan_fallbacks, 6);
    }
    EXPECT_LT(r.rmse_m, 3e-3);  // recovers and keeps tracking (measured 1.2 mm plan, 1.5 mm hold)
  }
}

// The experiments' setting: mocap noise, the state estimator (finite-difference q̇), valve
// dynamics. No fallbacks, admissible commands, and tracking still far better than quasi-static.
TEST(ClosedLoopTest, MpcWithEstimatorAndSensorNoise) {
  if (!testing::HaveCvodePlant()) GTEST_SKIP() << "needs the CvodePlant (plants library)";
  const ArmModel model = Sopra();
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 5;
  lo.estimator = true;
  lo.plant.tau_s = 0.06;
  lo.plant.dead_time_s = 0.04;
  lo.plant.position_noise_m = 2e-4;
  lo.plant.rotation_noise_rad = 1e-3;  // what the estimator's curvature sees
  lo.plant.pressure_noise_pa = 100;
  for (const std::string type : {"robust_mpc", "pressure_mpc"}) {
    MpcController c(model, ShippedMpcOptions(type, model));
    lo.du_max_pa = c.options().constraints.du_max_pa;
    const LoopResult r = RunLoop(c, model, lo);
    Report(type + " circle, valves, estimator, noise", r);
    EXPECT_EQ(r.inadmissible_commands, 0);
    EXPECT_EQ(r.fallbacks, 0);
    EXPECT_LT(r.rmse_m, 6e-3);
  }
}

// The paper circle's setting over its full two laps: the estimator on the mocap frames, the
// arm file's valves. A marginal tuning (weights.du = 3e-11) tracks the first lap at about 4.5 mm and
// then lets a distal-segment oscillation grow until it diverges (28 mm RMSE, 69 mm max).
TEST(ClosedLoopTest, RobustMpcStaysStableUnderValveDynamicsOverTwoLaps) {
  if (!testing::HaveCvodePlant()) GTEST_SKIP() << "needs the CvodePlant (plants library)";
  const ArmModel model = Sopra();
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 21;
  lo.metrics_from_s = 1;
  lo.estimator = true;
  lo.plant.tau_s = 0.06;
  lo.plant.dead_time_s = 0.04;
  MpcController c(model, ShippedMpcOptions("robust_mpc", model));
  lo.du_max_pa = c.options().constraints.du_max_pa;
  const LoopResult r = RunLoop(c, model, lo);
  Report("robust_mpc circle, two laps, valves, estimator", r);
  EXPECT_EQ(r.inadmissible_commands, 0);
  EXPECT_EQ(r.fallbacks, 0);
  EXPECT_LT(r.rmse_m, 6e-3);
  EXPECT_LT(r.max_error_m, 12e-3);
}

TEST(ClosedLoopTest, JointSpaceMpcTracksTheCircle) {
  const ArmModel model = Sopra();
  MpcController c(model, ShippedMpcOptions("joint_mpc", model));
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 5;
  lo.du_max_pa = c.options().constraints.du_max_pa;
  const LoopResult r = RunLoop(c, model, lo);
  Report("joint_mpc circle", r);
  EXPECT_LT(r.rmse_m, 1e-2);
  EXPECT_EQ(r.inadmissible_commands, 0);
  EXPECT_EQ(r.fallbacks, 0);
}

}  // namespace
}  // namespace softmpc


namespace softmpc {
namespace {

// The harness does not ignore the plant's step status: a plant that fails to integrate from
// t = 0.5 s ends the run with an exception naming the step (8 = 0.5 s at 15 Hz, rounded up),
// not a run that silently holds its last state.
TEST(ClosedLoopHarness, APlantStepFailureEndsTheRunWithAnErrorNamingTheStep) {
  const ArmModel model = Sopra();
  QuasiStaticController qs(model, ShippedQuasiStaticOptions());
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 2;
  lo.plant.fail_at_s = 0.5;
  try {
    RunLoop(qs, model, lo);
    ADD_FAILURE() << "RunLoop returned although the plant failed";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("plant step 8 returned status"), std::string::npos)
        << e.what();
  }
  lo.plant.fail_at_s = -1;  // the same loop without the failure runs to its end
  EXPECT_EQ(RunLoop(qs, model, lo).steps, 30);
}

TEST(QuasiStaticTest, BadReferenceHoldsTheCommandAndCounts) {
  const ArmModel model = Sopra();
  QuasiStaticController c(model, ShippedQuasiStaticOptions());
  Observation obs;
  obs.q = Eigen::VectorXd::Zero(4);
  obs.dq = Eigen::VectorXd::Zero(4);
  obs.chamber_pressures = Eigen::VectorXd::Constant(6, 10000.0);
  c.Reset(obs);
  ReferencePreview ref;
  ref.points = {Eigen::Vector3d(0.05, 0.0, -0.27)};
  const Eigen::VectorXd first = c.Compute(obs, ref).pseudo_pressures;
  EXPECT_FALSE(c.stats().fallback);
  // The closed-loop law, step by step: the measured tip (here the model's at q = 0, no mocap
  // tip given) is off by e, the target moves by feedback_gain·e, its static pressure u* comes
  // from IK started at the observed q, and the command moves gain·(u* − u₀) towards it through
  // the rate limiter.
  const QuasiStaticOptions qo = ShippedQuasiStaticOptions();
  ArmData data = model.MakeData();
  Kinematics(model, data, obs.q);
  const Eigen::Vector3d target = ref.points[0] + qo.feedback_gain * (ref.points[0] - data.tip);
  Eigen::VectorXd q_ik = obs.q, u_star(4), u0(4);
  SolveIk(model, data, target, qo.ik, q_ik);
  StaticPseudoPressure(model, data, q_ik, u_star);
  const CommandLimiter limiter(model, qo.du_max_pa, 0.0);
  limiter.ProjectAdmissible(u_star);
  ChamberToPseudo(model, obs.chamber_pressures, u0);
  Eigen::VectorXd expected = u0 + qo.gain * (u_star - u0);
  limiter.Apply(u0, expected);
  EXPECT_LT((first - expected).norm(), 1e-9 * expected.norm());
  EXPECT_LT((first - u_star).norm(), (u0 - u_star).norm());  // towards u*, not away
  EXPECT_LE((first - u0).cwiseAbs().maxCoeff(), qo.du_max_pa * (1 + 1e-12));
  ref.points = {Eigen::Vector3d(std::nan(""), 0, 0)};
  const Eigen::VectorXd held = c.Compute(obs, ref).pseudo_pressures;
  EXPECT_TRUE(c.stats().fallback);
  EXPECT_EQ(c.stats().fallback_count, 1);
  EXPECT_EQ(held, first);
  ref.points.clear();
  c.Compute(obs, ref);
  EXPECT_EQ(c.stats().fallback_count, 2);
}

}  // namespace
}  // namespace softmpc
