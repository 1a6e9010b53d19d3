// Robustness to a plant that is not the model: offset-free MPC (disturbance estimation), the
// tube under valve lag, and the closed-loop quasi-static baseline, each against the formulation
// without it on the same mismatched plant.
#include <gtest/gtest.h>

#include <iostream>
#include <random>
#include <sstream>

#include "closed_loop.h"
#include "controllers/mpc_controller.h"
#include "controllers/quasi_static_controller.h"
#include "controllers/reachability.h"
#include "model/actuation.h"
#include "model/dynamics.h"
#include "model/kinematics.h"
#include "model/linear_model.h"
#include "model/statics.h"
#include "plants/mismatch.h"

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
MpcOptions Shipped(const std::string& type, const ArmModel& model) {
  return LoadMpcOptions(type, model, YAML::LoadFile(ConfigFile(type)), ConfigFile(type));
}
QuasiStaticOptions ShippedQuasiStatic() {
  return LoadQuasiStaticOptions(YAML::LoadFile(ConfigFile("quasi_static")),
                                ConfigFile("quasi_static"));
}
ArmModel Scaled(const ArmModel& model, double actuation, double stiffness = 1.0) {
  MismatchOptions m;
  m.actuation_scale = actuation;
  m.stiffness_scale = stiffness;
  return PlantArmModel(model, m);
}
// A reachable static target: the model's tip at a moderate bend.
Eigen::Vector3d StaticTarget(const ArmModel& model) {
  ArmData data = model.MakeData();
  Eigen::VectorXd q(model.nq());
  q << 0.35, -0.1, 0.3, 0.15;
  Kinematics(model, data, q);
  return data.tip;
}
void Report(const std::string& what, const LoopResult& r) {
  std::cout << "[metrics] " << what << ": rmse " << r.rmse_m * 1e3 << " mm, final "
            << r.final_error_m * 1e3 << " mm, path ratio " << r.path_ratio << ", fallbacks "
            << r.fallbacks << "\n";
}

// Offset-free theory check on a linear plant: x⁺ = A_d x + B_d u + w_d + E_d d, the discrete
// model of the arm at the target (the controller relinearises its nonlinear model at every
// measured state, so the plant is also a model error), with an unknown constant generalized force
// d. The reference is a constant reachable point. With the disturbance estimate the steady-state
// tip error vanishes; without it d leaves a bias of millimetres.
double LinearPlantSteadyError(bool offset_free, Eigen::VectorXd* d_hat) {
  const ArmModel model = Sopra();
  const Eigen::Vector3d target = StaticTarget(model);
  MpcOptions o = Shipped("robust_mpc", model);
  o.disturbance.enabled = offset_free;
  o.disturbance.input = "commanded";
  o.input_delay_s = 0;  // the plant below has no valves
  o.disturbance.tip_offset = false;
  // The theory's MPC: no tube (its freedom in x_0 inside the initial box, corrected by K, settles
  // with x_0 ≠ x_meas: a bias of about 0.2 mm) and no input regularisation (R u pulls the
  // optimum off the target by about 0.05 mm).
  o.tube.enabled = false;
  o.weights.u = 0;
  MpcController c(model, o);
  // The plant: the linearisation at the static equilibrium of the target.
  ArmData data = model.MakeData();
  Eigen::VectorXd q_star(model.nq()), u_star(model.nu());
  q_star << 0.35, -0.1, 0.3, 0.15;
  StaticPseudoPressure(model, data, q_star, u_star);
  UpdateModel(model, data, q_star, Eigen::VectorXd::Zero(model.nq()));
  LinearModelOptions lo;
  lo.linearize_gravity = true;
  lo.disturbance_input = true;
  LinearModelWorkspace ws(model, lo);
  LinearModel plant;
  Discretize(model, data, o.period_s, ws, &plant);
  Eigen::VectorXd d(model.nq());
  d << 0.012, -0.008, 0.006, 0.004;  // N·m, of the order of a 20 % stiffness error
  Eigen::VectorXd x(plant.nx());
  x << q_star, Eigen::VectorXd::Zero(model.nq());
  Observation obs;
  obs.q = x.head(model.nq());
  obs.dq = x.tail(model.nq());
  Eigen::VectorXd p(model.num_chambers());
  PseudoToChamber(model, u_star, p);
  obs.chamber_pressures = p;
  c.Reset(obs);
  ReferencePreview ref;
  ref.points.assign(o.horizon + 1, target);
  for (int k = 0; k < 600; ++k) {
    obs.time_s = k * o.period_s;
    obs.q = x.head(model.nq());
    obs.dq = x.tail(model.nq());
    const Command& cmd = c.Compute(obs, ref);
    EXPECT_FALSE(c.stats().fallback) << "step " << k;
    obs.chamber_pressures = cmd.chamber_pressures;
    x = plant.Ad * x + plant.Bd * cmd.pseudo_pressures + plant.wd + plant.Ed * d;
  }
  Kinematics(model, data, x.head(model.nq()));
  if (d_hat && c.disturbance_estimator()) *d_hat = c.disturbance_estimator()->force();
  return (data.tip - target).norm();
}

TEST(OffsetFree, LinearPlantWithConstantDisturbanceHasNoSteadyStateError) {
  Eigen::VectorXd d_hat;
  const double with = LinearPlantSteadyError(true, &d_hat);
  const double without = LinearPlantSteadyError(false, nullptr);
  std::cout << "[metrics] linear plant steady error: offset-free " << with * 1e3
            << " mm, paper formulation " << without * 1e3 << " mm; d_hat " << d_hat.transpose()
            << "\n";
  EXPECT_GT(without, 1e-3);  // the disturbance is large enough to matter
  EXPECT_LT(with, 2e-6);
}

// The estimate of an injected constant generalized force on the CvodePlant: a tip force f makes
// the generalized force J(q)ᵀ f at the equilibrium the controller holds, computed here from the
// plant's final state independently of the estimator.
TEST(OffsetFree, EstimatesAnInjectedGeneralizedForceOnTheCvodePlant) {
  if (!testing::HaveCvodePlant()) GTEST_SKIP() << "needs the CvodePlant (plants library)";
  const ArmModel model = Sopra();
  MpcOptions o = Shipped("robust_mpc", model);
  o.disturbance.model = "generalized_force";
  MpcController c(model, o);
  LoopOptions lo;
  const Eigen::Vector3d target = StaticTarget(model);
  lo.reference = [target](double) { return target; };
  lo.duration_s = 8;
  lo.tip_force = Eigen::Vector3d(0.08, -0.05, -0.1);  // N
  const LoopResult r = RunLoop(c, model, lo);
  Report("robust_mpc static target, tip force", r);
  ArmData data = model.MakeData();
  Eigen::VectorXd q_final(model.nq());
  // The plant's final q is the controller's last observation.
  q_final = c.measured_state().head(model.nq());
  Kinematics(model, data, q_final);
  const Eigen::VectorXd expected = data.tip_jacobian.transpose() * lo.tip_force;
  const Eigen::VectorXd& d_hat = c.disturbance_estimator()->force();
  std::cout << "[metrics] J^T f " << expected.transpose() << ", d_hat " << d_hat.transpose()
            << "\n";
  EXPECT_LT((d_hat - expected).norm(), 0.05 * expected.norm());
  // The tube's x_0 freedom leaves about 0.3 mm at a static target (see the linear-plant test).
  EXPECT_LT(r.final_error_m, 0.5e-3);
}

// Static target with the plant's actuation 20 % weaker than the model's: the paper's formulation
// stops short by centimetres, the offset-free MPC (shipped defaults) reaches it.
TEST(OffsetFree, StaticTargetUnderWeakerActuation) {
  if (!testing::HaveCvodePlant()) GTEST_SKIP() << "needs the CvodePlant (plants library)";
  const ArmModel model = Sopra();
  const ArmModel plant = Scaled(model, 0.8);
  LoopOptions lo;
  const Eigen::Vector3d target = StaticTarget(model);
  lo.reference = [target](double) { return target; };
  lo.duration_s = 8;
  lo.plant_arm = &plant;
  lo.estimator = true;
  lo.plant.tau_s = 0.06;
  lo.plant.dead_time_s = 0.04;
  for (const std::string type : {"robust_mpc", "pressure_mpc"}) {
    MpcOptions o = Shipped(type, model);
    MpcController offset_free(model, o);
    lo.du_max_pa = o.constraints.du_max_pa;
    const LoopResult a = RunLoop(offset_free, model, lo);
    o.disturbance.enabled = false;
    MpcController paper(model, o);
    const LoopResult b = RunLoop(paper, model, lo);
    Report(type + " static target, actuation x0.8, offset-free", a);
    Report(type + " static target, actuation x0.8, paper", b);
    EXPECT_LT(a.final_error_m, 0.5e-3) << type;
    EXPECT_GT(b.final_error_m, 5e-3) << type;
    EXPECT_EQ(a.inadmissible_commands, 0);
    EXPECT_EQ(a.fallbacks, 0);
  }
}

// The closed-loop quasi-static baseline integrates the measured tip error, so a weaker actuation
// leaves no steady bias; the feedforward mode (IK + the model's static pressure) keeps it.
TEST(QuasiStaticClosedLoop, RemovesASteadyBiasTheFeedforwardModeKeeps) {
  if (!testing::HaveCvodePlant()) GTEST_SKIP() << "needs the CvodePlant (plants library)";
  const ArmModel model = Sopra();
  const ArmModel plant = Scaled(model, 0.8);
  LoopOptions lo;
  const Eigen::Vector3d target = StaticTarget(model);
  lo.reference = [target](double) { return target; };
  lo.duration_s = 10;
  lo.plant_arm = &plant;
  lo.plant.tau_s = 0.06;
  lo.plant.dead_time_s = 0.04;
  QuasiStaticOptions o = ShippedQuasiStatic();
  ASSERT_EQ(o.mode, "closed_loop");
  lo.du_max_pa = o.du_max_pa;
  QuasiStaticController closed(model, o);
  const LoopResult a = RunLoop(closed, model, lo);
  o.mode = "feedforward";
  QuasiStaticController ff(model, o);
  const LoopResult b = RunLoop(ff, model, lo);
  Report("quasi_static closed_loop static target, actuation x0.8", a);
  Report("quasi_static feedforward static target, actuation x0.8", b);
  EXPECT_LT(a.final_error_m, 0.5e-3);
  EXPECT_GT(b.final_error_m, 5e-3);
  EXPECT_EQ(a.inadmissible_commands, 0);
}

// robust_mpc leaves the valves out of its prediction. Over two laps of the paper circle with the
// valves 1.5× slower (lag 0.09 s, dead time 0.06 s) than the arm file's, the estimator on the mocap
// frames: no limit cycle (tip path ≤ 1.1 × the reference's). The paper's formulation (no
// disturbance estimate, the estimator's finite-difference q̇) limit-cycles here (path ratio ≈ 5,
// 37 mm RMSE). Measured, not asserted: the closed-loop quasi-static baseline tracks this case at
// 4.3 mm against robust_mpc's 6.9 mm; pressure_mpc, which predicts the valves, at 1.0 mm.
TEST(OffsetFree, RobustMpcHasNoLimitCycleWithSlowerValvesOverTwoLaps) {
  if (!testing::HaveCvodePlant()) GTEST_SKIP() << "needs the CvodePlant (plants library)";
  const ArmModel model = Sopra();
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 21;
  lo.metrics_from_s = 1;
  lo.estimator = true;
  lo.plant.tau_s = 0.06 * 1.5;
  lo.plant.dead_time_s = 0.04 * 1.5;
  MpcOptions o = Shipped("robust_mpc", model);
  MpcController c(model, o);
  lo.du_max_pa = o.constraints.du_max_pa;
  const LoopResult r = RunLoop(c, model, lo);
  // The paper's formulation: no disturbance estimate, the command assumed to act at once.
  MpcOptions paper_options = o;
  paper_options.disturbance.enabled = false;
  paper_options.input_delay_s = 0;
  paper_options.weights.initial_dq = 0.01;
  MpcController paper(model, paper_options);
  const LoopResult rp = RunLoop(paper, model, lo);
  QuasiStaticController qs(model, ShippedQuasiStatic());
  const LoopResult rq = RunLoop(qs, model, lo);
  Report("robust_mpc circle, valves x1.5", r);
  Report("robust_mpc paper formulation circle, valves x1.5", rp);
  Report("quasi_static circle, valves x1.5", rq);
  EXPECT_LE(r.path_ratio, 1.1);
  EXPECT_GT(rp.path_ratio, 1.5);  // the case is one that breaks the paper's formulation
  EXPECT_LT(r.rmse_m, rq.rmse_m);
  EXPECT_LT(r.rmse_m, rp.rmse_m / 3);
  EXPECT_EQ(r.inadmissible_commands, 0);
  EXPECT_EQ(r.fallbacks, 0);
}

// Motion capture with rotation noise (0.01 rad per frame component: q noise of the twin's order,
// and the estimator's finite-difference q̇ 15 × √2 times that): the filter told of the noise
// (measurement_noise.q_rad) and the MPC started from its q (filtered_q) pass less of it into the
// commands and track better over two laps than the shipped start from the raw q with the filter
// trusting it, and better than the filter told of the noise but the start from the raw q.
TEST(OffsetFree, StartingFromTheFiltersQKeepsAMeasuredQsNoiseOutOfTheCommands) {
  if (!testing::HaveCvodePlant()) GTEST_SKIP() << "needs the CvodePlant (plants library)";
  const ArmModel model = Sopra();
  auto run = [&](bool filtered_q, double measurement_q_rad, double* command_steps_pa) {
    MpcOptions o = Shipped("robust_mpc", model);
    o.disturbance.filtered_q = filtered_q;
    if (measurement_q_rad > 0) o.disturbance.measurement_q_rad = measurement_q_rad;
    MpcController c(model, o);
    LoopOptions lo;
    lo.reference = Circle(10.0);
    lo.duration_s = 21;
    lo.metrics_from_s = 1;
    lo.du_max_pa = o.constraints.du_max_pa;
    lo.estimator = true;
    lo.plant.rotation_noise_rad = 0.01;
    double ss = 0;
    long n = 0;
    Eigen::VectorXd last;
    lo.check = [&](int, const Controller&, const Observation&, const Command& cmd) {
      if (last.size() > 0) ss += (cmd.chamber_pressures - last).squaredNorm(), ++n;
      last = cmd.chamber_pressures;
    };
    const LoopResult r = RunLoop(c, model, lo);
    EXPECT_EQ(r.inadmissible_commands, 0);
    EXPECT_EQ(r.fallbacks, 0);
    *command_steps_pa = std::sqrt(ss / std::max(1L, n));
    return r;
  };
  double steps_shipped = 0, steps_told = 0, steps_filtered = 0;
  const LoopResult shipped = run(false, 0, &steps_shipped);
  const LoopResult told = run(false, 0.01, &steps_told);
  const LoopResult filtered = run(true, 0.01, &steps_filtered);
  Report("robust_mpc circle, mocap rotation noise 0.01 rad, shipped", shipped);
  Report("robust_mpc circle, the filter told of the noise", told);
  Report("robust_mpc circle, the filter told, started from its q", filtered);
  std::cout << "[metrics] RMS command step: shipped " << steps_shipped << " Pa, told "
            << steps_told << " Pa, filter's q " << steps_filtered << " Pa\n";
  EXPECT_LT(steps_filtered, 0.7 * steps_shipped);
  EXPECT_LT(steps_filtered, steps_told);
  EXPECT_LT(filtered.rmse_m, shipped.rmse_m);
  EXPECT_LT(filtered.rmse_m, told.rmse_m);
  EXPECT_LT(filtered.path_ratio, shipped.path_ratio);
}

// Stability no longer hangs on a hand-tuned input-rate weight: with the valves' delay in the
// prediction, robust_mpc follows two laps of the circle on a plant with half the damping (where
// the paper's formulation limit-cycles at any of these weights) for weights.du over two decades,
// the lab code's 3e-11 included.
TEST(OffsetFree, RobustMpcIsStableWithHalfTheDampingForAnyInputRateWeight) {
  if (!testing::HaveCvodePlant()) GTEST_SKIP() << "needs the CvodePlant (plants library)";
  const ArmModel model = Sopra();
  MismatchOptions m;
  m.damping_scale = 0.5;
  const ArmModel plant = PlantArmModel(model, m);
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 21;
  lo.metrics_from_s = 1;
  lo.estimator = true;
  lo.plant.tau_s = 0.06;
  lo.plant.dead_time_s = 0.04;
  lo.plant_arm = &plant;
  for (double du : {1e-12, 3e-11, 1e-10}) {
    MpcOptions o = Shipped("robust_mpc", model);
    o.weights.du = du;
    lo.du_max_pa = o.constraints.du_max_pa;
    MpcController c(model, o);
    const LoopResult r = RunLoop(c, model, lo);
    std::ostringstream what;
    what << "robust_mpc circle, damping x0.5, du " << du;
    Report(what.str(), r);
    EXPECT_LE(r.path_ratio, 1.05) << "du " << du;
    EXPECT_LT(r.rmse_m, 3e-3) << "du " << du;
    EXPECT_EQ(r.inadmissible_commands, 0);
    EXPECT_EQ(r.fallbacks, 0) << "du " << du;
  }
  MpcOptions paper = Shipped("robust_mpc", model);
  paper.disturbance.enabled = false;
  paper.input_delay_s = 0;
  paper.weights.initial_dq = 0.01;
  MpcController cp(model, paper);
  const LoopResult rp = RunLoop(cp, model, lo);
  Report("robust_mpc paper formulation circle, damping x0.5", rp);
  EXPECT_GT(rp.path_ratio, 1.5);
}

}  // namespace
}  // namespace softmpc

namespace softmpc {
namespace {

// The reachability check the robustness figure holds its claims to: the paper circle needs
// 52.1 kPa (80 % of p_max) on the nominal arm, computed independently by the model test
// Reachability.DesignCirclesNeedTheStatedPressures; with actuation ×0.8 it needs more than p_max.
// The robustness figure's reachable circle (8 cm at z = −0.275 m) stays below 90 % for every
// mismatch case and for the arm identified from the real logs (worst: 69 %).
TEST(Reachability, PaperCircleAndTheReachableCircleUnderMismatch) {
  const ArmModel model = Sopra();
  auto circle = [](double radius, double z = -0.26) {
    return [radius, z](double t) {
      const double a = 2 * M_PI * t / 10.0;
      return Eigen::Vector3d(radius * std::cos(a), radius * std::sin(a), z);
    };
  };
  const Reachability paper = StaticReachability(model, circle(0.10), 0, 10);
  // 53.2 kPa here; the model test's finer scan of the configuration family finds 52 kPa.
  EXPECT_NEAR(paper.peak_load * model.p_max(), 52.1e3, 1.5e3);
  EXPECT_TRUE(paper.Reachable(0.9));
  EXPECT_FALSE(StaticReachability(Scaled(model, 0.8), circle(0.10), 0, 10).Reachable(0.9));
  const ArmModel identified =
      ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra_identified.yaml");
  for (const ArmModel* arm : {&model, &identified}) {
    for (double act : {0.8, 1.0, 1.2}) {
      for (double stiff : {0.8, 1.0, 1.2}) {
        MismatchOptions m;
        m.actuation_scale = act;
        m.stiffness_scale = stiff;
        m.mass_scale = 1.3;
        const Reachability r =
            StaticReachability(PlantArmModel(*arm, m), circle(0.08, -0.275), 0, 10);
        std::cout << "[metrics] 8 cm circle, masses x1.3, " << (arm == &model ? "nominal" : "identified")
                  << " arm, actuation x" << act << ", stiffness x" << stiff << ": peak load "
                  << r.peak_load << "\n";
        EXPECT_TRUE(r.Reachable(0.9)) << act << " " << stiff;
      }
    }
  }
}

}  // namespace
}  // namespace softmpc

namespace softmpc {
namespace {

// A wall-time cap too short for any iteration returns the warm start with status time_limit;
// that is no plan: every such step is a counted fallback, and the commands stay admissible.
// The other half of the rule: an iteration-capped solve whose iterate meets its constraints
// (capped_feasibility_tolerance) is a plan, not a fallback. Ipopt capped at a few iterations
// returns such iterates (the dynamics are linear equalities it satisfies after its first steps).
TEST(CappedSolves, ACappedFeasibleIterateIsAcceptedAsAPlan) {
  const ArmModel model = Sopra();
  MpcOptions o = Shipped("robust_mpc", model);
  o.solver_type = "ipopt";
  o.solver.max_iter = 4;
  MpcController c(model, o);
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 2;
  lo.du_max_pa = o.constraints.du_max_pa;
  int capped_accepted = 0, capped_rejected = 0;
  lo.check = [&](int, const Controller& ctl, const Observation&, const Command&) {
    if (ctl.stats().status != SolveStatus::kIterationLimit) return;
    const double violation = c.ocp().MaxViolation(c.solution().z);
    if (ctl.stats().fallback) {
      ++capped_rejected;
      EXPECT_GT(violation, o.capped_feasibility_tolerance);  // rejected only when infeasible
    } else {
      ++capped_accepted;
      EXPECT_LE(violation, o.capped_feasibility_tolerance);
    }
  };
  const LoopResult r = RunLoop(c, model, lo);
  EXPECT_GT(capped_accepted, 0);
  EXPECT_EQ(r.fallbacks, capped_rejected);
  EXPECT_EQ(r.inadmissible_commands, 0);
}

// The same rule with the structured back-end: QPs capped at 2 interior-point iterations return
// iterates that need not meet their rows; accepted only when they do. (3 until issue 29's fifth
// round, whose adaptive fraction to the boundary solves these QPs within 3.)
TEST(CappedSolves, ACappedRtiQpIsAPlanOnlyWhenFeasible) {
  const ArmModel model = Sopra();
  MpcOptions o = Shipped("robust_mpc", model);
  o.solver_type = "rti";
  o.sqp.qp_backend = "riccati";  // the cap is the interior point's (solver.qp)
  o.sqp.qp.max_iterations = 2;
  MpcController c(model, o);
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 2;
  lo.du_max_pa = o.constraints.du_max_pa;
  int capped = 0, capped_rejected = 0;
  lo.check = [&](int, const Controller& ctl, const Observation&, const Command&) {
    if (ctl.stats().status != SolveStatus::kIterationLimit) return;
    ++capped;
    const double violation = c.ocp().MaxViolation(c.solution().z);
    if (ctl.stats().fallback) {
      ++capped_rejected;
      EXPECT_GT(violation, o.capped_feasibility_tolerance);
    } else {
      EXPECT_LE(violation, o.capped_feasibility_tolerance);
    }
  };
  const LoopResult r = RunLoop(c, model, lo);
  EXPECT_GT(capped, 0);
  EXPECT_EQ(r.fallbacks, capped_rejected);
  EXPECT_EQ(r.inadmissible_commands, 0);
}

TEST(CappedSolves, ACapWithoutProgressIsAFallbackNotAPlan) {
  const ArmModel model = Sopra();
  MpcOptions o = Shipped("robust_mpc", model);
  o.solver_type = "ipopt";
  o.solver.max_wall_time_s = 1e-9;
  o.solver.max_cpu_time_s = 1e-9;
  MpcController c(model, o);
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 1;
  lo.du_max_pa = o.constraints.du_max_pa;
  int capped = 0;
  lo.check = [&](int, const Controller& ctl, const Observation&, const Command&) {
    const SolveStatus s = ctl.stats().status;
    if (s == SolveStatus::kTimeLimit || s == SolveStatus::kIterationLimit) {
      ++capped;
      EXPECT_TRUE(ctl.stats().fallback);
    }
  };
  const LoopResult r = RunLoop(c, model, lo);
  EXPECT_GT(capped, 0);
  EXPECT_EQ(r.fallbacks, capped);
  EXPECT_EQ(r.inadmissible_commands, 0);
}

}  // namespace
}  // namespace softmpc

namespace softmpc {
namespace {

// robust_mpc with a modelled dead time (input_delay_s) and the measured-pressure time update: the
// measured pressures act through both pieces of the delayed hold (B_d + B_1). With B_d alone the
// filter's prediction misses the B_1 part and the arm stops following (48 mm, path ratio 0.57).
// The tube's lag check runs on the continuous linearisation. With a fractional input delay the
// period's discrete model is assembled from two pieces, and the check used to read the
// continuous matrices of that assembled model, which were never set: every gain failed the check
// and the tube was switched off without a word. The delay moves when the nominal plan's inputs
// arrive, not the plant the tube acts on, so the checked gain must be the undelayed one.
TEST(TubeLagCheck, AFractionalInputDelayKeepsTheCheckedTubeGain) {
  const ArmModel model = Sopra();
  ArmData data = model.MakeData();
  Eigen::VectorXd q(model.nq()), u(model.nu()), p(model.num_chambers());
  q << 0.35, -0.1, 0.3, 0.15;
  StaticPseudoPressure(model, data, q, u);
  PseudoToChamber(model, u, p);
  Kinematics(model, data, q);
  Observation obs;
  obs.q = q;
  obs.dq = Eigen::VectorXd::Zero(model.nq());
  obs.chamber_pressures = p;
  ReferencePreview ref;
  MpcOptions o = Shipped("robust_mpc", model);
  ref.points.assign(o.horizon + 1, data.tip);
  auto gain = [&](double delay_s) {
    MpcOptions od = o;
    od.input_delay_s = delay_s;
    MpcController c(model, od);
    c.Reset(obs);
    c.Compute(obs, ref);
    EXPECT_FALSE(c.stats().fallback);
    return Eigen::MatrixXd(c.tube_gain());
  };
  const Eigen::MatrixXd k0 = gain(0.0);
  ASSERT_GT(k0.norm(), 0) << "the shipped gain passes the lag check undelayed";
  for (double delay : {0.1, 0.5 * o.period_s, 1.25 * o.period_s}) {
    const Eigen::MatrixXd kd = gain(delay);
    EXPECT_LT((kd - k0).norm(), 1e-6 * k0.norm()) << "input_delay_s " << delay;
  }
}

TEST(OffsetFree, MeasuredPressureUpdateWithAModelledDeadTime) {
  if (!testing::HaveCvodePlant()) GTEST_SKIP() << "needs the CvodePlant (plants library)";
  const ArmModel model = Sopra();
  MpcOptions o = Shipped("robust_mpc", model);
  o.input_delay_s = 0.04;
  MpcController c(model, o);
  LoopOptions lo;
  lo.reference = Circle(10.0);
  lo.duration_s = 11;
  lo.metrics_from_s = 1;
  lo.estimator = true;
  lo.plant.tau_s = 0.06;
  lo.plant.dead_time_s = 0.04;
  lo.du_max_pa = o.constraints.du_max_pa;
  const LoopResult r = RunLoop(c, model, lo);
  Report("robust_mpc with input_delay_s 0.04, circle, valves", r);
  EXPECT_LT(r.rmse_m, 10e-3);
  EXPECT_GT(r.path_ratio, 0.95);
  EXPECT_LT(r.path_ratio, 1.1);
  EXPECT_EQ(r.fallbacks, 0);
}

}  // namespace
}  // namespace softmpc
