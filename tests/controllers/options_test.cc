// Controller options: the shipped YAML files load, mirror the in-class defaults, and bad files
// fail with ConfigError naming the file, the key and what was expected.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "common/strict_reader.h"
#include "controllers/curvature_pid_controller.h"
#include "controllers/factory.h"
#include "controllers/inverse_dynamics_controller.h"
#include "controllers/osc_controller.h"
#include "controllers/mpc_controller.h"
#include "controllers/quasi_static_controller.h"

namespace softmpc {
namespace {

ArmModel Sopra() { return ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml"); }
std::string ConfigFile(const std::string& type) {
  return std::string(SOFTMPC_SOURCE_DIR) + "/config/controllers/" + type + ".yaml";
}

void ExpectSame(const MpcOptions& a, const MpcOptions& b) {
  EXPECT_EQ(a.type, b.type);
  EXPECT_DOUBLE_EQ(a.period_s, b.period_s);
  EXPECT_EQ(a.horizon, b.horizon);
  EXPECT_DOUBLE_EQ(a.weights.tip, b.weights.tip);
  EXPECT_DOUBLE_EQ(a.weights.tip_terminal, b.weights.tip_terminal);
  EXPECT_DOUBLE_EQ(a.weights.joint, b.weights.joint);
  EXPECT_DOUBLE_EQ(a.weights.joint_terminal, b.weights.joint_terminal);
  EXPECT_DOUBLE_EQ(a.weights.dq, b.weights.dq);
  EXPECT_DOUBLE_EQ(a.weights.u, b.weights.u);
  EXPECT_DOUBLE_EQ(a.weights.du, b.weights.du);
  EXPECT_DOUBLE_EQ(a.weights.initial_q, b.weights.initial_q);
  EXPECT_DOUBLE_EQ(a.weights.initial_dq, b.weights.initial_dq);
  EXPECT_DOUBLE_EQ(a.weights.initial_pressure, b.weights.initial_pressure);
  EXPECT_DOUBLE_EQ(a.constraints.du_max_pa, b.constraints.du_max_pa);
  EXPECT_EQ(a.constraints.pressure_limits, b.constraints.pressure_limits);
  EXPECT_DOUBLE_EQ(a.constraints.pressure_box_pa, b.constraints.pressure_box_pa);
  EXPECT_EQ(a.constraints.pressure_steps, b.constraints.pressure_steps);
  EXPECT_EQ(a.constraints.rate_steps, b.constraints.rate_steps);
  EXPECT_DOUBLE_EQ(a.model_actuation_scale, b.model_actuation_scale);
  EXPECT_EQ(a.constraints.terminal_zero_velocity, b.constraints.terminal_zero_velocity);
  EXPECT_EQ(a.constraints.initial_box_q, b.constraints.initial_box_q);
  EXPECT_EQ(a.constraints.initial_box_dq, b.constraints.initial_box_dq);
  EXPECT_DOUBLE_EQ(a.constraints.initial_box_pressure_pa, b.constraints.initial_box_pressure_pa);
  EXPECT_EQ(a.tube.enabled, b.tube.enabled);
  EXPECT_DOUBLE_EQ(a.tube.weight_q, b.tube.weight_q);
  EXPECT_DOUBLE_EQ(a.tube.weight_dq, b.tube.weight_dq);
  EXPECT_DOUBLE_EQ(a.tube.weight_pressure, b.tube.weight_pressure);
  EXPECT_DOUBLE_EQ(a.tube.weight_u, b.tube.weight_u);
  EXPECT_DOUBLE_EQ(a.tube.max_correction_pa, b.tube.max_correction_pa);
  EXPECT_EQ(a.tube.dare.max_doubling_iterations, b.tube.dare.max_doubling_iterations);
  EXPECT_EQ(a.tube.dare.max_refinement_steps, b.tube.dare.max_refinement_steps);
  EXPECT_EQ(a.tube.dare.max_value_iterations, b.tube.dare.max_value_iterations);
  EXPECT_DOUBLE_EQ(a.tube.dare.tolerance, b.tube.dare.tolerance);
  EXPECT_EQ(a.tube.lag_check.enabled, b.tube.lag_check.enabled);
  EXPECT_EQ(a.tube.lag_check.scales, b.tube.lag_check.scales);
  EXPECT_DOUBLE_EQ(a.tube.lag_check.max_spectral_radius, b.tube.lag_check.max_spectral_radius);
  EXPECT_EQ(a.tube.lag_check.bisection_steps, b.tube.lag_check.bisection_steps);
  const DisturbanceOptions &da = a.disturbance, &db = b.disturbance;
  EXPECT_EQ(da.enabled, db.enabled);
  EXPECT_EQ(da.model, db.model);
  EXPECT_EQ(da.input, db.input);
  EXPECT_EQ(da.filtered_velocity, db.filtered_velocity);
  EXPECT_EQ(da.filtered_q, db.filtered_q);
  EXPECT_EQ(da.tip_offset, db.tip_offset);
  EXPECT_DOUBLE_EQ(da.tip_offset_time_constant_s, db.tip_offset_time_constant_s);
  EXPECT_DOUBLE_EQ(da.process_q_rad, db.process_q_rad);
  EXPECT_DOUBLE_EQ(da.process_noise_period_s, db.process_noise_period_s);
  EXPECT_DOUBLE_EQ(da.process_dq_radps, db.process_dq_radps);
  EXPECT_DOUBLE_EQ(da.process_pressure_pa, db.process_pressure_pa);
  EXPECT_EQ(da.process_force_nm, db.process_force_nm);
  EXPECT_EQ(da.process_gain, db.process_gain);
  EXPECT_DOUBLE_EQ(da.measurement_q_rad, db.measurement_q_rad);
  EXPECT_DOUBLE_EQ(da.measurement_dq_radps, db.measurement_dq_radps);
  EXPECT_DOUBLE_EQ(da.measurement_pressure_pa, db.measurement_pressure_pa);
  EXPECT_DOUBLE_EQ(da.initial_force_nm, db.initial_force_nm);
  EXPECT_DOUBLE_EQ(da.initial_gain, db.initial_gain);
  EXPECT_DOUBLE_EQ(da.max_force_nm, db.max_force_nm);
  EXPECT_DOUBLE_EQ(da.max_gain, db.max_gain);
  EXPECT_EQ(a.pressure_states, b.pressure_states);
  EXPECT_DOUBLE_EQ(a.pressure_tau_s, b.pressure_tau_s);
  EXPECT_EQ(a.obstacle_penalty, b.obstacle_penalty);
  EXPECT_DOUBLE_EQ(a.obstacles.weight, b.obstacles.weight);
  EXPECT_DOUBLE_EQ(a.obstacles.sharpness, b.obstacles.sharpness);
  EXPECT_EQ(a.obstacles.terminal, b.obstacles.terminal);
  EXPECT_EQ(a.obstacles.centers.size(), b.obstacles.centers.size());
  EXPECT_DOUBLE_EQ(a.obstacles.radius, b.obstacles.radius);
  EXPECT_EQ(a.obstacles.radii, b.obstacles.radii);
  EXPECT_EQ(a.joint_set_slack, b.joint_set_slack);
  EXPECT_DOUBLE_EQ(a.soft.quadratic_weight, b.soft.quadratic_weight);
  EXPECT_DOUBLE_EQ(a.soft.linear_weight, b.soft.linear_weight);
  EXPECT_EQ(a.soft.terminal, b.soft.terminal);
  EXPECT_EQ(a.soft.start_q, b.soft.start_q);
  EXPECT_EQ(a.soft.targets.size(), b.soft.targets.size());
  EXPECT_DOUBLE_EQ(a.soft.finder.q_limit_rad, b.soft.finder.q_limit_rad);
  EXPECT_EQ(a.soft.finder.trials, b.soft.finder.trials);
  EXPECT_EQ(a.soft.finder.samples_per_check, b.soft.finder.samples_per_check);
  EXPECT_EQ(a.soft.finder.box_samples, b.soft.finder.box_samples);
  EXPECT_DOUBLE_EQ(a.soft.finder.clearance_m, b.soft.finder.clearance_m);
  EXPECT_DOUBLE_EQ(a.soft.finder.min_target_fraction, b.soft.finder.min_target_fraction);
  EXPECT_DOUBLE_EQ(a.soft.finder.target_tolerance_rad, b.soft.finder.target_tolerance_rad);
  EXPECT_EQ(a.soft.finder.grow_steps, b.soft.finder.grow_steps);
  EXPECT_EQ(a.soft.finder.bisection_steps, b.soft.finder.bisection_steps);
  EXPECT_EQ(a.soft.finder.seed, b.soft.finder.seed);
  EXPECT_EQ(a.joint_space, b.joint_space);
  EXPECT_DOUBLE_EQ(a.ik.damping, b.ik.damping);
  EXPECT_EQ(a.ik.max_iterations, b.ik.max_iterations);
  EXPECT_DOUBLE_EQ(a.ik.tolerance_m, b.ik.tolerance_m);
  EXPECT_DOUBLE_EQ(a.ik.max_step_rad, b.ik.max_step_rad);
  EXPECT_DOUBLE_EQ(a.solver.tol, b.solver.tol);
  EXPECT_DOUBLE_EQ(a.solver.acceptable_tol, b.solver.acceptable_tol);
  EXPECT_DOUBLE_EQ(a.solver.constr_viol_tol, b.solver.constr_viol_tol);
  EXPECT_EQ(a.solver.max_iter, b.solver.max_iter);
  EXPECT_DOUBLE_EQ(a.solver.max_cpu_time_s, b.solver.max_cpu_time_s);
  EXPECT_DOUBLE_EQ(a.solver.max_wall_time_s, b.solver.max_wall_time_s);
  EXPECT_EQ(a.solver.print_level, b.solver.print_level);
  EXPECT_EQ(a.solver.mu_strategy, b.solver.mu_strategy);
  EXPECT_EQ(a.solver.hessian_approximation, b.solver.hessian_approximation);
  EXPECT_EQ(a.solver.warm_start_multipliers, b.solver.warm_start_multipliers);
  EXPECT_DOUBLE_EQ(a.solver.input_scale_pa, b.solver.input_scale_pa);
  EXPECT_EQ(a.solver_type, b.solver_type);
  EXPECT_EQ(a.sqp.type, b.sqp.type);
  EXPECT_EQ(a.sqp.max_iterations, b.sqp.max_iterations);
  EXPECT_EQ(a.sqp.rti_iterations, b.sqp.rti_iterations);
  EXPECT_DOUBLE_EQ(a.sqp.step_tolerance, b.sqp.step_tolerance);
  EXPECT_DOUBLE_EQ(a.sqp.cost_tolerance, b.sqp.cost_tolerance);
  EXPECT_EQ(a.sqp.qp.max_iterations, b.sqp.qp.max_iterations);
  EXPECT_DOUBLE_EQ(a.sqp.qp.tolerance, b.sqp.qp.tolerance);
  EXPECT_EQ(a.sqp.dump_qps_file, b.sqp.dump_qps_file);
  EXPECT_EQ(a.fallback, b.fallback);
  EXPECT_DOUBLE_EQ(a.input_delay_s, b.input_delay_s);
  EXPECT_EQ(a.linearize_gravity, b.linearize_gravity);
  EXPECT_DOUBLE_EQ(a.gravity_fd_step_rad, b.gravity_fd_step_rad);
  EXPECT_DOUBLE_EQ(a.feasibility_tolerance, b.feasibility_tolerance);
  EXPECT_DOUBLE_EQ(a.capped_feasibility_tolerance, b.capped_feasibility_tolerance);
}

TEST(ControllerOptionsTest, ShippedFilesMirrorInClassDefaults) {
  const ArmModel model = Sopra();
  for (const std::string type :
       {"robust_mpc", "pressure_mpc", "obstacle_mpc", "joint_mpc", "soft_mpc"}) {
    SCOPED_TRACE(type);
    const MpcOptions loaded =
        LoadMpcOptions(type, model, YAML::LoadFile(ConfigFile(type)), ConfigFile(type));
    ExpectSame(loaded, DefaultMpcOptions(type, model));
  }
  const QuasiStaticOptions qs =
      LoadQuasiStaticOptions(YAML::LoadFile(ConfigFile("quasi_static")), "qs");
  const QuasiStaticOptions qd;
  EXPECT_DOUBLE_EQ(qs.period_s, qd.period_s);
  EXPECT_DOUBLE_EQ(qs.du_max_pa, qd.du_max_pa);
  EXPECT_DOUBLE_EQ(qs.gain, qd.gain);
  EXPECT_DOUBLE_EQ(qs.ik.damping, qd.ik.damping);
  const OscOptions osc = LoadOscOptions(YAML::LoadFile(ConfigFile("osc")), "osc");
  const OscOptions od;
  EXPECT_DOUBLE_EQ(osc.command.period_s, od.command.period_s);
  EXPECT_DOUBLE_EQ(osc.command.du_max_pa_per_s, od.command.du_max_pa_per_s);
  EXPECT_DOUBLE_EQ(osc.kp_per_s2, od.kp_per_s2);
  EXPECT_DOUBLE_EQ(osc.kd_per_s, od.kd_per_s);
  EXPECT_DOUBLE_EQ(osc.error_saturation_m, od.error_saturation_m);
  EXPECT_DOUBLE_EQ(osc.k_null_nms, od.k_null_nms);
  EXPECT_EQ(osc.null_space, od.null_space);
  EXPECT_DOUBLE_EQ(osc.pinv_threshold, od.pinv_threshold);
  EXPECT_DOUBLE_EQ(osc.pinv_damping, od.pinv_damping);
  EXPECT_DOUBLE_EQ(osc.inertia_threshold_per_kg, od.inertia_threshold_per_kg);
  EXPECT_DOUBLE_EQ(osc.inertia_damping_per_kg, od.inertia_damping_per_kg);
  EXPECT_DOUBLE_EQ(osc.potential_field.strength_m2ps2, od.potential_field.strength_m2ps2);
  EXPECT_DOUBLE_EQ(osc.potential_field.cutoff_m, od.potential_field.cutoff_m);
  EXPECT_DOUBLE_EQ(osc.potential_field.radius_m, od.potential_field.radius_m);
  EXPECT_TRUE(osc.obstacles.empty());
  const InverseDynamicsOptions id =
      LoadInverseDynamicsOptions(YAML::LoadFile(ConfigFile("inverse_dynamics")), "id");
  const InverseDynamicsOptions idd;
  EXPECT_DOUBLE_EQ(id.command.period_s, idd.command.period_s);
  EXPECT_DOUBLE_EQ(id.command.du_max_pa_per_s, idd.command.du_max_pa_per_s);
  EXPECT_DOUBLE_EQ(id.kp_per_s2, idd.kp_per_s2);
  EXPECT_DOUBLE_EQ(id.kd_per_s, idd.kd_per_s);
  EXPECT_DOUBLE_EQ(id.k_null_per_s, idd.k_null_per_s);
  EXPECT_DOUBLE_EQ(id.error_saturation_m, idd.error_saturation_m);
  EXPECT_DOUBLE_EQ(id.pinv_threshold, idd.pinv_threshold);
  EXPECT_DOUBLE_EQ(id.pinv_damping, idd.pinv_damping);
  const CurvaturePidOptions pid =
      LoadCurvaturePidOptions(YAML::LoadFile(ConfigFile("curvature_pid")), "pid");
  const CurvaturePidOptions pd;
  EXPECT_DOUBLE_EQ(pid.command.period_s, pd.command.period_s);
  EXPECT_DOUBLE_EQ(pid.command.du_max_pa_per_s, pd.command.du_max_pa_per_s);
  EXPECT_EQ(pid.kp_pa_per_rad, pd.kp_pa_per_rad);
  EXPECT_EQ(pid.ki_pa_per_rad_s, pd.ki_pa_per_rad_s);
  EXPECT_EQ(pid.kd_pa_s_per_rad, pd.kd_pa_s_per_rad);
  EXPECT_DOUBLE_EQ(pid.integral_limit_pa, pd.integral_limit_pa);
  EXPECT_DOUBLE_EQ(pid.ik.damping, pd.ik.damping);
  EXPECT_EQ(pid.ik.max_iterations, pd.ik.max_iterations);
  // The defaults are the paper's setting.
  const MpcOptions d = DefaultMpcOptions("robust_mpc", model);
  EXPECT_NEAR(1.0 / d.period_s, 15.0, 1e-12);
  EXPECT_EQ(d.horizon, 7);
  EXPECT_EQ(d.weights.tip, 500.0);
  EXPECT_EQ(d.weights.dq, 1e-4);
}

TEST(ControllerOptionsTest, FactoryBuildsEveryTypeFromItsFile) {
  const ArmModel model = Sopra();
  for (const auto& type : ControllerTypes()) {
    auto c = MakeControllerFromFile(ConfigFile(type), model);
    ASSERT_TRUE(c);
    EXPECT_EQ(c->name(), type);
    // The MPCs and quasi-static run at the paper's 15 Hz; the lab's controllers at their own.
    const double rate = type == "osc" ? 80.0 : (type == "inverse_dynamics" || type == "curvature_pid") ? 50.0 : 15.0;
    EXPECT_NEAR(c->period(), 1.0 / rate, 1e-12) << type;
  }
  auto def = MakeController("robust_mpc", model, YAML::Node(), "<none>");
  EXPECT_EQ(def->horizon(), 7);
}

void ExpectConfigError(const std::string& yaml, const std::string& type, const std::string& key,
                       const std::string& why_part) {
  const ArmModel model = Sopra();
  try {
    MakeController(type, model, YAML::Load(yaml), "scenario.yaml");
    ADD_FAILURE() << "no error for " << yaml;
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "scenario.yaml");
    EXPECT_EQ(e.key(), key) << e.what();
    EXPECT_THAT(e.why(), ::testing::HasSubstr(why_part));
  }
}

TEST(ControllerOptionsTest, BadDisturbanceOptionsNameTheKey) {
  ExpectConfigError("disturbance: {process_noise: {q_rad: -1.0e-5}}\n", "robust_mpc",
                    "disturbance.process_noise.q_rad", "in (0, 10]");
  ExpectConfigError("disturbance: {measurement_noise: {dq_radps: 0}}\n", "pressure_mpc",
                    "disturbance.measurement_noise.dq_radps", "in (0, 1000]");
  // One standard deviation per curvature coordinate: this arm has nq = 4.
  ExpectConfigError("disturbance: {process_noise: {force_nm: [1.0e-4, 1.0e-4, 1.0e-4]}}\n",
                    "robust_mpc", "disturbance.process_noise.force_nm", "nq = 4");
  ExpectConfigError("disturbance: {process_noise: {gain: [0.001, 0.001]}}\n", "robust_mpc",
                    "disturbance.process_noise.gain", "nu = 4");
  ExpectConfigError("disturbance: {model: input_offset}\n", "robust_mpc", "disturbance.model",
                    "generalized_force");
  ExpectConfigError("disturbance: {max_gain: 1.5}\n", "robust_mpc", "disturbance.max_gain", "in (0, 1)");
  ExpectConfigError("disturbance: {inputs: measured}\n", "robust_mpc", "disturbance.inputs",
                    "unknown key");
  ExpectConfigError("tube: {lag_check: {scales: []}}\n", "robust_mpc", "tube.lag_check.scales",
                    "empty");
  ExpectConfigError("tube: {lag_check: {max_spectral_radius: 1.2}}\n", "robust_mpc",
                    "tube.lag_check.max_spectral_radius", "(0, 1]");
  ExpectConfigError("mode: open_loop\n", "quasi_static", "mode", "closed_loop");
  // A scalar noise is broadcast to every coordinate.
  const ArmModel model = Sopra();
  const MpcOptions o = LoadMpcOptions("robust_mpc", model,
                                      YAML::Load("disturbance: {process_noise: {force_nm: 2.0e-4}}"),
                                      "scenario.yaml");
  EXPECT_EQ(o.disturbance.process_force_nm, Eigen::VectorXd::Constant(4, 2e-4));
}

TEST(ControllerOptionsTest, BadOptionsNameFileKeyAndExpectation) {
  ExpectConfigError("horizon: 7\nhorizn: 8\n", "robust_mpc", "horizn", "unknown key");
  ExpectConfigError("weights: {tip: 1, tipp: 2}\n", "robust_mpc", "weights.tipp", "tip_terminal");
  ExpectConfigError("weights: {tip: lots}\n", "robust_mpc", "weights.tip", "expected a number");
  ExpectConfigError("constraints: {pressure_limits: circle}\n", "robust_mpc",
                    "constraints.pressure_limits", "hexagon");
  ExpectConfigError("constraints: {initial_box_q_rad: [1, 2]}\n", "robust_mpc",
                    "constraints.initial_box_q_rad", "list of 4");
  ExpectConfigError("obstacles: {centres_m: [[0, 0]]}\n", "obstacle_mpc", "obstacles.centres_m[0]",
                    "list of 3");
  ExpectConfigError("type: joint_mpc\n", "robust_mpc", "type", "expected 'robust_mpc'");
  ExpectConfigError("horizon: 0\n", "robust_mpc", "horizon", "in [1, 2000]");
  ExpectConfigError("gain: 2\n", "quasi_static", "gain", "in (0, 1]");
  ExpectConfigError("{}", "lqr", "type", "robust_mpc");
  ExpectConfigError("solver: {mu_strategy: fast}\n", "pressure_mpc", "solver.mu_strategy",
                    "adaptive");
  ExpectConfigError("joint_set: {finder: {min_target_fraction: 2}}\n", "soft_mpc",
                    "joint_set.finder.min_target_fraction", "in [0, 1]");
  ExpectConfigError("joint_set: {targets: [[0, 0]]}\n", "soft_mpc", "joint_set.targets[0]",
                    "3");
  ExpectConfigError("obstacles: {centres_m: [[0, 0.1, -0.26]], radii_m: [0.01, 0.02]}\n", "soft_mpc",
                    "obstacles.radii_m", "one radius per centre");
  // The straight arm's tip (the set's default start) inside the sphere: no set.
  ExpectConfigError("obstacles: {centres_m: [[0, 0, -0.29]], radius_m: 0.03}\n", "soft_mpc",
                    "obstacles.centres_m", "start configuration");
}

// `input_delay_s: valves` is the arm file's valve dead time, plus their lag when the prediction
// has no pressure states, computed here from the arm file's numbers; any other word is refused.
// solver.max_wall_time_s caps every back-end: Ipopt's step and, for rti / sqp, each QP; the
// dead-time form is a choice of two.
TEST(ControllerOptionsTest, WallTimeCapReachesTheStructuredBackEndAndDeadTimeIsAChoice) {
  const ArmModel model = Sopra();
  const MpcOptions o = LoadMpcOptions(
      "robust_mpc", model, YAML::Load("solver: {type: rti, max_wall_time_s: 0.002}"), "t.yaml");
  EXPECT_EQ(o.solver.max_wall_time_s, 0.002);
  EXPECT_EQ(o.sqp.qp.max_wall_time_s, 0.002);
  EXPECT_EQ(LoadMpcOptions("robust_mpc", model, YAML::Load("solver: {dead_time: delay_line}"),
                           "t.yaml")
                .sqp.dead_time,
            "delay_line");
  try {
    LoadMpcOptions("robust_mpc", model, YAML::Load("solver: {dead_time: states}"), "t.yaml");
    ADD_FAILURE() << "solver.dead_time: states accepted";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("solver.dead_time"));
  }
}

// The estimator's process noise is per step of process_noise.per_period_s: at 100 Hz each
// standard deviation is √(0.01 / (1/15)) of the file's, so a random walk spreads as fast per
// second as at 15 Hz (per step as given, robust_mpc wandered around the circle on Bullet).
TEST(ControllerOptionsTest, ProcessNoiseScalesWithTheSquareRootOfThePeriod) {
  const ArmModel model = Sopra();
  MpcOptions o = LoadMpcOptions("robust_mpc", model, YAML::LoadFile(ConfigFile("robust_mpc")),
                                ConfigFile("robust_mpc"));
  ASSERT_TRUE(o.disturbance.enabled);
  EXPECT_NEAR(o.disturbance.process_noise_period_s, 1.0 / 15, 1e-15);
  const MpcController at15(model, o);
  EXPECT_DOUBLE_EQ(at15.disturbance_estimator()->options().process_q_rad,
                   o.disturbance.process_q_rad);
  o.period_s = 0.01;
  o.horizon = 50;
  const MpcController at100(model, o);
  const double s = std::sqrt(0.01 * 15);
  const DisturbanceOptions& d = at100.disturbance_estimator()->options();
  EXPECT_NEAR(d.process_q_rad, s * o.disturbance.process_q_rad, 1e-18);
  EXPECT_NEAR(d.process_pressure_pa, s * o.disturbance.process_pressure_pa, 1e-9);
  EXPECT_LT((d.process_force_nm - s * o.disturbance.process_force_nm).cwiseAbs().maxCoeff(), 1e-18);
  EXPECT_LT((d.process_gain - s * o.disturbance.process_gain).cwiseAbs().maxCoeff(), 1e-18);
  // 0: per step at any rate, as given.
  o.disturbance.process_noise_period_s = 0;
  const MpcController per_step(model, o);
  EXPECT_EQ(per_step.disturbance_estimator()->options().process_q_rad, o.disturbance.process_q_rad);
}

TEST(ControllerOptionsTest, InputDelayFromTheArmFilesValves) {
  const ArmModel model = Sopra();
  double tau = 0, dead = 0;
  for (const auto& v : model.params().valves) {
    tau += v.tau_s / model.params().valves.size();
    dead += v.dead_time_s / model.params().valves.size();
  }
  ASSERT_GT(tau, 0);
  const YAML::Node valves = YAML::Load("input_delay_s: valves");
  EXPECT_NEAR(LoadMpcOptions("robust_mpc", model, valves, "t.yaml").input_delay_s, dead + tau,
              1e-15);
  EXPECT_NEAR(LoadMpcOptions("pressure_mpc", model, valves, "t.yaml").input_delay_s, dead, 1e-15);
  EXPECT_NEAR(LoadMpcOptions("robust_mpc", model, YAML::Load("{}"), "t.yaml").input_delay_s,
              dead + tau, 1e-15);
  // The default follows the model it predicts with: with pressure states the lag is theirs.
  EXPECT_NEAR(LoadMpcOptions("robust_mpc", model, YAML::Load("pressure_states: {enabled: true}"),
                             "t.yaml")
                  .input_delay_s,
              dead, 1e-15);
  EXPECT_DOUBLE_EQ(
      LoadMpcOptions("robust_mpc", model, YAML::Load("input_delay_s: 0.02"), "t.yaml").input_delay_s,
      0.02);
  EXPECT_NEAR(LoadMpcOptions("pressure_mpc", model, YAML::Load("pressure_states: {tau_s: valves}"),
                             "t.yaml")
                  .pressure_tau_s,
              tau, 1e-15);
  // An arm with other valves gives other numbers (the shipped ideal-valve arm).
  const ArmModel ideal =
      ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra_ideal_valves.yaml");
  EXPECT_NEAR(LoadMpcOptions("robust_mpc", ideal, valves, "t.yaml").input_delay_s, 0.001, 1e-15);
  EXPECT_EQ(LoadMpcOptions("pressure_mpc", ideal, valves, "t.yaml").input_delay_s, 0.0);
  EXPECT_NEAR(DefaultMpcOptions("pressure_mpc", ideal).pressure_tau_s, 0.001, 1e-15);
  ExpectConfigError("input_delay_s: valve\n", "robust_mpc", "input_delay_s", "'valves'");
  ExpectConfigError("input_delay_s: [0.1]\n", "robust_mpc", "input_delay_s", "'valves'");
  ExpectConfigError("input_delay_s: -0.1\n", "robust_mpc", "input_delay_s", "[0, 10]");
}

// Physically absurd but finite options are refused at their key, before a controller
// is built (before: horizon 10000 ended in std::bad_alloc, a period of 1e9 s or a negative rate
// limit in a message naming "<options>", an inverted tolerance pair in Ipopt's own words).
TEST(ControllerOptionsTest, AbsurdValuesAreRefusedAtTheirKeyWithTheirBounds) {
  ExpectConfigError("horizon: 10000\n", "robust_mpc", "horizon", "got 10000");
  ExpectConfigError("period_s: 1.0e9\n", "pressure_mpc", "period_s", "in (0, 10]");
  ExpectConfigError("period_s: 0\n", "quasi_static", "period_s", "in (0, 10]");
  ExpectConfigError("weights: {tip: -1}\n", "robust_mpc", "weights.tip", "in [0, 1e+10]");
  ExpectConfigError("weights: {du: 1.0e30}\n", "robust_mpc", "weights.du", "got 1e+30");
  ExpectConfigError("constraints: {du_max_pa: -5}\n", "robust_mpc", "constraints.du_max_pa",
                    "in (0, ");
  ExpectConfigError("constraints: {pressure_box_pa: 1.0e23}\n", "robust_mpc",
                    "constraints.pressure_box_pa", "got 1e+23");
  ExpectConfigError("constraints: {initial_box_q_rad: [0.01, -0.01, 0.01, 0.01]}\n", "robust_mpc",
                    "constraints.initial_box_q_rad", "entry 1");
  ExpectConfigError("solver: {max_iter: 0}\n", "robust_mpc", "solver.max_iter", "in [1, 100000]");
  ExpectConfigError("solver: {type: osqp}\n", "robust_mpc", "solver.type", "ipopt");
  ExpectConfigError("solver: {qp: osqp}\n", "robust_mpc", "solver.qp", "condensed");
  ExpectConfigError("solver: {qp_max_iterations: 0}\n", "robust_mpc", "solver.qp_max_iterations",
                    "in [1, 1000]");
  ExpectConfigError("solver: {max_wall_time_s: 1.0e7}\n", "robust_mpc", "solver.max_wall_time_s",
                    "in (0, 3600]");
  ExpectConfigError("solver: {tol: 1.0e-3, acceptable_tol: 1.0e-5}\n", "robust_mpc",
                    "solver.acceptable_tol", "≥ solver.tol");
  ExpectConfigError("solver: {dump_qps_file: /nonexistent-softmpc-dir/qps.dump}\n", "robust_mpc",
                    "solver.dump_qps_file", "'/nonexistent-softmpc-dir' of");
  ExpectConfigError("solver: {dump_qps_file: " SOFTMPC_SOURCE_DIR "}\n", "robust_mpc",
                    "solver.dump_qps_file", "the directory");
  ExpectConfigError("solver: {type: ipopt, dump_qps_file: qps.dump}\n", "robust_mpc",
                    "solver.dump_qps_file", "rti or sqp");
  ExpectConfigError("input_delay_s: 0.5\n", "pressure_mpc", "input_delay_s",
                    "shorter than the horizon");
  ExpectConfigError("pressure_states: {tau_s: -0.1}\n", "pressure_mpc", "pressure_states.tau_s",
                    "in (0, 10]");
  ExpectConfigError("tube: {dare: {tolerance: 2}}\n", "robust_mpc", "tube.dare.tolerance",
                    "in (0, 1)");
  ExpectConfigError("tube: {lag_check: {scales: [1.0, -0.5]}}\n", "robust_mpc",
                    "tube.lag_check.scales", "entry 1");
  ExpectConfigError("obstacles: {radius_m: 1.0e4}\n", "obstacle_mpc", "obstacles.radius_m",
                    "in [0, 10]");
  ExpectConfigError("joint_set: {start_q_rad: [0, 0]}\n", "soft_mpc", "joint_set.start_q_rad",
                    "list of 4");
  ExpectConfigError("joint_set: {finder: {seed: -3}}\n", "soft_mpc", "joint_set.finder.seed",
                    "got -3");
  ExpectConfigError("ik: {max_iterations: 0}\n", "quasi_static", "ik.max_iterations", "in [1, ");
  ExpectConfigError("max_offset_m: 1.0\n", "quasi_static", "max_offset_m", "in [0, 1)");
  // The bounds do not refuse what the shipped files hold at the edges of the sensible range.
  const ArmModel model = Sopra();
  EXPECT_NO_THROW(MakeController("robust_mpc", model,
                                 YAML::Load("horizon: 100\nweights: {u: 0, du: 0}\n"
                                            "solver: {max_wall_time_s: 1.0e-4}\n"),
                                 "scenario.yaml"));
}

// A controller file with a syntax error or a repeated key: the file, the line and column, and no
// yaml-cpp exception text (before: "cannot read YAML: yaml-cpp: error at line …", and a repeated
// key silently kept its first value).
TEST(ControllerOptionsTest, BrokenFilesAreReportedWithLineAndColumn) {
  const ArmModel model = Sopra();
  const auto dir = std::filesystem::path(::testing::TempDir()) / "softmpc_controller_files";
  std::filesystem::create_directories(dir);
  auto expect = [&](const std::string& name, const char* text, const std::string& why) {
    const auto file = dir / name;
    if (text) std::ofstream(file) << text;
    try {
      MakeControllerFromFile(file, model);
      ADD_FAILURE() << "no error for " << name;
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.file(), file.string());
      EXPECT_THAT(e.why(), ::testing::HasSubstr(why)) << e.what();
      EXPECT_THAT(std::string(e.what()), ::testing::Not(::testing::HasSubstr("yaml-cpp")));
    }
  };
  expect("syntax.yaml", "type: robust_mpc\nweights: {tip: 1\n", "line ");
  expect("twice.yaml", "type: robust_mpc\nhorizon: 7\nhorizon: 9\n", "duplicate key (line 3");
  expect("untyped.yaml", "horizon: 7\n", "controller type");
  std::filesystem::remove(dir / "missing.yaml");
  expect("missing.yaml", nullptr, "file not found");
}

TEST(ControllerOptionsTest, SoftMpcFindsItsJointSetFromTheYamlObstacles) {
  const ArmModel model = Sopra();
  auto free = MakeController("soft_mpc", model, YAML::Node(), "<none>");
  EXPECT_EQ(dynamic_cast<MpcController&>(*free).joint_set().status,
            JointSetStatus::kStandardLimits);
  auto c = MakeController(
      "soft_mpc", model,
      YAML::Load("obstacles: {centres_m: [[0, 0.1, -0.26]], radii_m: [0.025]}\n"
                 "joint_set: {targets: [[0.1, 0, -0.26], [-0.1, 0, -0.26], [0, -0.1, -0.26]]}\n"),
      "scenario.yaml");
  const JointSet& set = dynamic_cast<MpcController&>(*c).joint_set();
  EXPECT_EQ(set.status, JointSetStatus::kFound);
  EXPECT_EQ(set.valid_targets, 3);
  EXPECT_LT(set.q_upper.minCoeff(), 1.5);  // some face cut by the obstacle
}

}  // namespace
}  // namespace softmpc

namespace softmpc {
namespace {

// A controller reports the variant its options make, not the type it was asked for: robust_mpc
// with the obstacle penalty enabled is an obstacle_mpc; pressure_mpc without its pressure states
// is a robust_mpc. Two variants at once are refused at the key that adds the second.
TEST(ControllerOptionsTest, AnMpcReportsTheVariantItsOptionsMake) {
  const ArmModel model = Sopra();
  auto name = [&](const std::string& type, const std::string& yaml) {
    return MakeController(type, model, YAML::Load(yaml), "scenario.yaml")->name();
  };
  EXPECT_EQ(name("robust_mpc", "{}"), "robust_mpc");
  EXPECT_EQ(name("robust_mpc", "obstacles: {enabled: true}\n"), "obstacle_mpc");
  EXPECT_EQ(name("robust_mpc", "pressure_states: {enabled: true}\n"), "pressure_mpc");
  EXPECT_EQ(name("pressure_mpc", "pressure_states: {enabled: false}\n"), "robust_mpc");
  EXPECT_EQ(name("obstacle_mpc", "pressure_states: {enabled: true}\n"), "obstacle_mpc");
  EXPECT_EQ(name("soft_mpc", "{}"), "soft_mpc");
  ExpectConfigError("joint_set: {enabled: true}\n", "obstacle_mpc", "joint_set.enabled",
                    "one variant");
  // Options built in code report the same way.
  MpcOptions o = DefaultMpcOptions("robust_mpc", model);
  o.obstacle_penalty = true;
  EXPECT_EQ(MpcVariantOf(o), "obstacle_mpc");
  EXPECT_EQ(MpcController(model, o).name(), "obstacle_mpc");
}

// IsValid's "KEY must ..." messages are reported at KEY; others at the options as a whole.
TEST(ControllerOptionsTest, ValidityMessagesAreReportedAtTheKeyTheyName) {
  auto thrown = [](const std::string& why) -> ConfigError {
    try {
      ThrowInvalid("c.yaml", why);
    } catch (const ConfigError& e) {
      return e;
    }
    ADD_FAILURE() << "no throw";
    return ConfigError("", "", "");
  };
  ConfigError e = thrown("obstacles.radii_m must be ≥ 0");
  EXPECT_EQ(e.file(), "c.yaml");
  EXPECT_EQ(e.key(), "obstacles.radii_m");
  EXPECT_EQ(e.why(), "must be ≥ 0");
  e = thrown("tube weights must be > 0");
  EXPECT_EQ(e.key(), "<options>");
  EXPECT_EQ(e.why(), "tube weights must be > 0");
  e = thrown("period_s must be > 0");
  EXPECT_EQ(e.key(), "period_s");
  EXPECT_EQ(thrown("Mode: closed loop must be").key(), "<options>");
}

}  // namespace
}  // namespace softmpc
