#include "controllers/mpc_options.h"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <limits>
#include <stdexcept>

#include "common/strict_reader.h"

namespace softmpc {

const std::vector<MpcVariant>& MpcVariants() {
  static const std::vector<MpcVariant> variants = {
      {"robust_mpc", "task-space tracking, q̇/u/Δu regularisation, tube gain from the DARE"},
      {"pressure_mpc", "robust_mpc with pseudo-pressure states (the valves' first-order lag)"},
      {"obstacle_mpc", "robust_mpc + obstacle penalty Σ L·exp(−l‖E(q_k) − o_i‖²)"},
      {"joint_mpc", "IK of the reference preview, then joint-space tracking (prior art)"},
      {"soft_mpc", "robust_mpc + soft joint set A_I q_k ≤ b_I + ε_k, slack cost εᵀEε + ρ‖ε‖₁ (Algorithm 1)"},
  };
  return variants;
}

bool IsMpcType(const std::string& type) {
  const auto& v = MpcVariants();
  return std::any_of(v.begin(), v.end(), [&](const MpcVariant& m) { return type == m.type; });
}

bool MpcOptions::IsValid(const ArmModel& model, std::string* why) const {
  auto fail = [&](const std::string& s) {
    if (why) *why = s;
    return false;
  };
  if (!IsMpcType(type)) {
    std::string list;
    for (const MpcVariant& v : MpcVariants()) list += (list.empty() ? "" : ", ") + std::string(v.type);
    return fail("type must be one of " + list);
  }
  if (!(period_s > 0)) return fail("period_s must be > 0");
  if (horizon < 1) return fail("horizon must be ≥ 1");
  if (!(model_actuation_scale > 0 && model_actuation_scale <= 100))
    return fail("model_actuation_scale must be in (0, 100]");
  for (double w : {weights.tip, weights.tip_terminal, weights.joint, weights.joint_terminal,
                   weights.dq, weights.u, weights.du, weights.initial_q, weights.initial_dq,
                   weights.initial_pressure})
    if (!(w >= 0)) return fail("weights must be ≥ 0");
  if (!constraints.IsValid(model.nq(), why)) return false;
  if (!(tube.weight_q > 0 && tube.weight_dq > 0 && tube.weight_pressure > 0 && tube.weight_u > 0))
    return fail("tube weights must be > 0");
  if (!(tube.max_correction_pa >= 0)) return fail("tube.max_correction_pa must be ≥ 0");
  if (!tube.dare.IsValid(why)) return false;
  if (!tube.lag_check.IsValid(why)) return false;
  if (disturbance.enabled) {
    std::string w;
    const std::string key = disturbance.Invalid(model.nq(), model.nu(), &w);
    if (!key.empty()) return fail("disturbance." + key + " " + w);
  }
  if (pressure_states && !(pressure_tau_s > 0)) return fail("pressure_states.tau_s must be > 0");
  if (!(input_delay_s >= 0 && input_delay_s < horizon * period_s))
    return fail("input_delay_s must be in [0, horizon·period_s)");
  if (!(feasibility_tolerance > 0)) return fail("feasibility_tolerance must be > 0");
  if (!(gravity_fd_step_rad > 0)) return fail("gravity_fd_step_rad must be > 0");
  if (!(obstacles.weight >= 0) || !(obstacles.sharpness > 0))
    return fail("obstacles.weight must be ≥ 0 and obstacles.sharpness > 0");
  if (!(obstacles.radius >= 0)) return fail("obstacles.radius_m must be ≥ 0");
  for (double r : obstacles.radii)
    if (!(r >= 0)) return fail("obstacles.radii_m must be ≥ 0");
  if (!obstacles.radii.empty() && obstacles.radii.size() != obstacles.centers.size())
    return fail("obstacles.radii_m must be empty or have one radius per centre");
  if (!(soft.quadratic_weight >= 0 && soft.linear_weight >= 0 &&
        soft.quadratic_weight + soft.linear_weight > 0))
    return fail("joint_set weights must be ≥ 0, not both 0");
  if (soft.start_q.size() != 0 && soft.start_q.size() != model.nq())
    return fail("joint_set.start_q_rad must be empty or have nq entries");
  if (!soft.finder.IsValid(why)) return false;
  if (!ik.IsValid(why)) return false;
  if (solver_type != "ipopt" && solver_type != "rti" && solver_type != "sqp")
    return fail("solver.type must be ipopt, rti or sqp");
  if (!solver.IsValid(why)) return false;
  if (solver_type != "ipopt" && !sqp.IsValid(why)) return false;
  if (fallback != "plan" && fallback != "hold") return fail("fallback must be 'plan' or 'hold'");
  return true;
}

namespace {
// The mean over the chambers of one valve parameter.
double MeanValve(const ArmModel& model, double ValveParams::*field) {
  const auto& valves = model.params().valves;
  double mean = 0;
  for (const auto& v : valves) mean += v.*field / valves.size();
  return mean;
}
}  // namespace

double ValveLag(const ArmModel& model) { return MeanValve(model, &ValveParams::tau_s); }

double ValveInputDelay(const ArmModel& model, bool pressure_states) {
  return MeanValve(model, &ValveParams::dead_time_s) + (pressure_states ? 0.0 : ValveLag(model));
}

std::string MpcVariantOf(const MpcOptions& o) {
  if (o.obstacle_penalty) return "obstacle_mpc";
  if (o.joint_set_slack) return "soft_mpc";
  if (o.joint_space) return "joint_mpc";
  return o.pressure_states ? "pressure_mpc" : "robust_mpc";
}

MpcOptions DefaultMpcOptions(const std::string& type, const ArmModel& model) {
  MpcOptions o;
  o.type = type;
  if (type == "pressure_mpc") {
    o.pressure_states = true;
    o.input_delay_s = ValveInputDelay(model, true);   // `valves`: their dead time
    o.weights.initial_dq = 1.0;  // the lag is modelled: no need for q̇_0 freedom
    o.weights.du = 1e-10;        // 3e-11 chatters on the identified arm (docs/robustness.md)
  } else if (type == "obstacle_mpc") {
    o.obstacle_penalty = true;
    o.solver_type = "ipopt";  // the penalty is not convex (docs/solver.md)
  } else if (type == "joint_mpc") {
    o.joint_space = true;
  } else if (type == "soft_mpc") {
    o.joint_set_slack = true;
  } else if (type == "robust_mpc") {
    // One Gauss-Newton step zig-zags where the tip cannot reach the reference (docs/solver.md).
    o.sqp.tip_second_order = true;
    // Its nominal x_0 keeps an offset from the measurement that the zero step loses: start the
    // step QP's interior point there (SqpOptions::qp_guess_initial_state).
    o.sqp.qp_guess_initial_state = true;
    // The valves as the dead time they delay the command by on average (ValveInputDelay): a
    // prediction that has the input arrive at once re-plans against a lagging arm and
    // limit-cycles as soon as the plant is less damped or its valves slower.
    o.input_delay_s = ValveInputDelay(model, false);
    o.weights.initial_dq = 1.0;
    o.weights.du = 1e-10;
  } else {
    throw std::invalid_argument("unknown MPC type '" + type + "'");
  }
  o.pressure_tau_s = ValveLag(model);  // `pressure_states.tau_s: valves`
  const int nq = model.nq();
  o.disturbance.process_force_nm = Eigen::VectorXd::Constant(nq, 1e-4);
  o.disturbance.process_gain = Eigen::VectorXd::Constant(model.nu(), 3e-3);
  o.disturbance.process_noise_period_s = 1.0 / 15.0;  // the shipped files' rate
  if (type == "robust_mpc" || type == "pressure_mpc") {
    // A tight prior and a slow gain: the first valve transients, read through a loose prior,
    // throw the gain estimate to its bound within 0.3 s (robust_mpc on Bullet: a 12 cm start
    // excursion); a fast gain chases the cross-coupling of a real arm's chambers, which no
    // diagonal gain has, and oscillates (identified arm: path ratio 2.1 and 3.4).
    o.disturbance.initial_force_nm = 0.002;
    o.disturbance.initial_gain = 0.02;
    o.disturbance.process_gain.setConstant(1e-4);
  }
  if (model.num_segments() == 2) {
    // The lab's boxes per segment (θx, θy), repeated for each section of a segment.
    const Eigen::Vector4d box_q(0.004, 0.002, 0.006, 0.006), box_dq(0.15, 0.15, 0.5, 0.5);
    o.constraints.initial_box_q.resize(nq);
    o.constraints.initial_box_dq.resize(nq);
    for (int i = 0; i < model.num_sections(); ++i) {
      const int s = model.segment_of_section(i);
      o.constraints.initial_box_q.segment<2>(2 * i) = box_q.segment<2>(2 * s);
      o.constraints.initial_box_dq.segment<2>(2 * i) = box_dq.segment<2>(2 * s);
    }
  } else {
    o.constraints.initial_box_q = Eigen::VectorXd::Constant(nq, 0.005);
    o.constraints.initial_box_dq = Eigen::VectorXd::Constant(nq, 0.3);
  }
  return o;
}

MpcOptions LoadMpcOptions(const std::string& type, const ArmModel& model, const YAML::Node& node,
                          const std::string& source) {
  MpcOptions o = DefaultMpcOptions(type, model);
  StrictReader r(node, source);
  std::string file_type = type;
  r.Read("type", &file_type);
  if (file_type != type) r.Fail("type", "expected '" + type + "', got '" + file_type + "'");
  // Physical bounds per key (SI): beyond them a value is a typo, refused at its key.
  const double pressure_hi = 10 * model.p_max();  // Pa
  constexpr double kWeightHi = 1e10;
  r.Read("period_s", &o.period_s, Positive(10.0));
  r.Read("horizon", &o.horizon, 1, 2000);
  {
    StrictReader w = r.Child("weights");
    w.Read("tip", &o.weights.tip, NonNegative(kWeightHi));
    w.Read("tip_terminal", &o.weights.tip_terminal, NonNegative(kWeightHi));
    w.Read("joint", &o.weights.joint, NonNegative(kWeightHi));
    w.Read("joint_terminal", &o.weights.joint_terminal, NonNegative(kWeightHi));
    w.Read("dq", &o.weights.dq, NonNegative(kWeightHi));
    w.Read("u", &o.weights.u, NonNegative(kWeightHi));
    w.Read("du", &o.weights.du, NonNegative(kWeightHi));
    w.Read("initial_q", &o.weights.initial_q, NonNegative(kWeightHi));
    w.Read("initial_dq", &o.weights.initial_dq, NonNegative(kWeightHi));
    w.Read("initial_pressure", &o.weights.initial_pressure, NonNegative(kWeightHi));
    w.Finish();
  }
  {
    StrictReader c = r.Child("constraints");
    c.Read("du_max_pa", &o.constraints.du_max_pa, Positive(pressure_hi));
    c.ReadChoice("pressure_limits", {"hexagon", "box"}, &o.constraints.pressure_limits);
    c.Read("pressure_box_pa", &o.constraints.pressure_box_pa, Positive(pressure_hi));
    c.ReadChoice("pressure_steps", {"quarter", "quarter_floor", "all"}, &o.constraints.pressure_steps);
    c.ReadChoice("rate_steps", {"all", "pressure_steps"}, &o.constraints.rate_steps);
    c.ReadChoice("rate_from", {"applied", "nominal"}, &o.constraints.rate_from);
    c.ReadChoice("saturation", {"line", "radial"}, &o.constraints.saturation);
    c.Read("terminal_zero_velocity", &o.constraints.terminal_zero_velocity);
    c.Read("initial_box_q_rad", &o.constraints.initial_box_q, model.nq(), true, NonNegative(10.0));
    c.Read("initial_box_dq_radps", &o.constraints.initial_box_dq, model.nq(), true,
           NonNegative(1e3));
    c.Read("initial_box_pressure_pa", &o.constraints.initial_box_pressure_pa,
           NonNegative(pressure_hi));
    c.Finish();
  }
  {
    StrictReader t = r.Child("tube");
    t.Read("enabled", &o.tube.enabled);
    t.Read("weight_q", &o.tube.weight_q, Positive(kWeightHi));
    t.Read("weight_dq", &o.tube.weight_dq, Positive(kWeightHi));
    t.Read("weight_pressure", &o.tube.weight_pressure, Positive(kWeightHi));
    t.Read("weight_u", &o.tube.weight_u, Positive(kWeightHi));
    t.Read("max_correction_pa", &o.tube.max_correction_pa, NonNegative(pressure_hi));
    StrictReader d = t.Child("dare");
    d.Read("max_doubling_iterations", &o.tube.dare.max_doubling_iterations, 1, 1000);
    d.Read("max_refinement_steps", &o.tube.dare.max_refinement_steps, 0, 100);
    d.Read("max_value_iterations", &o.tube.dare.max_value_iterations, 0, 10000000);
    d.Read("tolerance", &o.tube.dare.tolerance, {0.0, 1.0, true, true});
    d.Finish();
    StrictReader l = t.Child("lag_check");
    l.Read("enabled", &o.tube.lag_check.enabled);
    if (l.Has("scales")) {
      Eigen::VectorXd scales;
      l.Read("scales", &scales, -1, false, Positive(100.0));
      o.tube.lag_check.scales.assign(scales.data(), scales.data() + scales.size());
    }
    l.Read("max_spectral_radius", &o.tube.lag_check.max_spectral_radius, Positive(1.0));
    l.Read("bisection_steps", &o.tube.lag_check.bisection_steps, 1, 50);
    l.Finish();
    std::string why;
    if (!o.tube.lag_check.IsValid(&why)) {
      const std::string k = why.substr(0, why.find(' '));
      l.Fail(k.substr(k.rfind('.') + 1), why);
    }
    t.Finish();
  }
  {
    StrictReader d = r.Child("disturbance");
    d.Read("enabled", &o.disturbance.enabled);
    d.ReadChoice("model", {"generalized_force", "input_gain", "force_and_gain"},
                 &o.disturbance.model);
    d.ReadChoice("input", {"measured", "commanded"}, &o.disturbance.input);
    d.Read("filtered_velocity", &o.disturbance.filtered_velocity);
    d.Read("filtered_q", &o.disturbance.filtered_q);
    d.Read("tip_offset", &o.disturbance.tip_offset);
    d.Read("tip_offset_time_constant_s", &o.disturbance.tip_offset_time_constant_s, Positive(100.0));
    StrictReader pn = d.Child("process_noise");
    pn.Read("q_rad", &o.disturbance.process_q_rad, Positive(10.0));
    pn.Read("dq_radps", &o.disturbance.process_dq_radps, Positive(1e3));
    pn.Read("pressure_pa", &o.disturbance.process_pressure_pa, Positive(1e6));
    pn.Read("per_period_s", &o.disturbance.process_noise_period_s, {0.0, 10.0, true, true});
    // One standard deviation per coordinate, or one number for all of them.
    auto per_coordinate = [&](const char* key, int n, const char* what, const char* symbol,
                              Eigen::VectorXd* out) {
      if (!pn.Has(key)) return;
      YAML::Node f = pn.Raw(key);
      if (f.IsSequence() && static_cast<int>(f.size()) != n)
        pn.Fail(key, "expected one standard deviation per " + std::string(what) + " (" + symbol +
                         " = " + std::to_string(n) + " for this arm) or one number, got " +
                         std::to_string(f.size()) + " entries");
      pn.Read(key, out, n, true, Positive(10.0));
    };
    per_coordinate("force_nm", model.nq(), "curvature coordinate", "nq",
                   &o.disturbance.process_force_nm);
    per_coordinate("gain", model.nu(), "pseudo-pressure", "nu", &o.disturbance.process_gain);
    pn.Finish();
    StrictReader mn = d.Child("measurement_noise");
    mn.Read("q_rad", &o.disturbance.measurement_q_rad, Positive(10.0));
    mn.Read("dq_radps", &o.disturbance.measurement_dq_radps, Positive(1e3));
    mn.Read("pressure_pa", &o.disturbance.measurement_pressure_pa, Positive(1e6));
    mn.Finish();
    d.Read("initial_force_nm", &o.disturbance.initial_force_nm, Positive(10.0));
    d.Read("max_force_nm", &o.disturbance.max_force_nm, Positive(100.0));
    d.Read("initial_gain", &o.disturbance.initial_gain, Positive(10.0));
    d.Read("max_gain", &o.disturbance.max_gain, {0.0, 1.0, true, true});
    d.Finish();
    std::string why;
    const std::string key = o.disturbance.Invalid(model.nq(), model.nu(), &why);
    if (!key.empty()) d.Fail(key, why);
  }
  {
    StrictReader p = r.Child("pressure_states");
    p.Read("enabled", &o.pressure_states);
    if (p.Has("tau_s") && p.Raw("tau_s").IsScalar() && p.Raw("tau_s").Scalar() == "valves")
      o.pressure_tau_s = ValveLag(model);
    else
      p.Read("tau_s", &o.pressure_tau_s, Positive(10.0));
    p.Finish();
  }
  {
    StrictReader ob = r.Child("obstacles");
    ob.Read("enabled", &o.obstacle_penalty);
    ob.Read("weight", &o.obstacles.weight, NonNegative(kWeightHi));
    ob.Read("sharpness_per_m2", &o.obstacles.sharpness, Positive(1e12));
    ob.Read("terminal", &o.obstacles.terminal);
    ob.Read("radius_m", &o.obstacles.radius, NonNegative(10.0));
    {
      StrictReader d = ob.Child("detour");
      d.Read("enabled", &o.obstacles.detour);
      d.Read("margin_m", &o.obstacles.detour_margin_m, NonNegative(1.0));
      d.Finish();
    }
    if (ob.Has("radii_m")) {
      Eigen::VectorXd radii;
      ob.Read("radii_m", &radii, -1, false, NonNegative(10.0));
      o.obstacles.radii.assign(radii.data(), radii.data() + radii.size());
    }
    ob.Read("centres_m", DeprecatedAlias{"centers"}, &o.obstacles.centers, "[x, y, z] points (m)");
    ob.Finish();
  }
  {
    StrictReader j = r.Child("joint_set");
    j.Read("enabled", &o.joint_set_slack);
    j.Read("quadratic_weight", &o.soft.quadratic_weight, NonNegative(kWeightHi));
    j.Read("linear_weight", &o.soft.linear_weight, NonNegative(kWeightHi));
    if (j.Has("smoothing_rad")) {  // the Huber smoothing of the former eliminated slack
      double ignored = 0;
      j.Read("smoothing_rad", &ignored);
      std::cerr << "softmpc: warning: " << j.Path("smoothing_rad")
                << " is deprecated and ignored: the joint set's slack is exact (soft rows)\n";
    }
    j.Read("terminal", &o.soft.terminal);
    if (j.Has("start_q_rad"))
      j.Read("start_q_rad", &o.soft.start_q, -1, false, {-10.0, 10.0});
    if (o.soft.start_q.size() != 0 && o.soft.start_q.size() != model.nq())
      j.Fail("start_q_rad", fmt::format("expected [] or a list of {} numbers, got {}", model.nq(),
                                        o.soft.start_q.size()));
    j.Read("targets", &o.soft.targets, "[x, y, z] points (m)");
    StrictReader f = j.Child("finder");
    f.Read("q_limit_rad", &o.soft.finder.q_limit_rad, Positive(10.0));
    f.Read("trials", &o.soft.finder.trials, 1, 1000000);
    f.Read("box_samples", &o.soft.finder.box_samples, 1, 1000000);
    f.Read("samples_per_check", &o.soft.finder.samples_per_check, 1, 10000);
    f.Read("clearance_m", &o.soft.finder.clearance_m, NonNegative(1.0));
    f.Read("min_target_fraction", &o.soft.finder.min_target_fraction, NonNegative(1.0));
    f.Read("target_tolerance_rad", &o.soft.finder.target_tolerance_rad, NonNegative(10.0));
    f.Read("grow_steps", &o.soft.finder.grow_steps, 0, 1000);
    f.Read("bisection_steps", &o.soft.finder.bisection_steps, 0, 60);
    int seed = static_cast<int>(o.soft.finder.seed);
    f.Read("seed", &seed, 0, std::numeric_limits<int>::max());
    o.soft.finder.seed = static_cast<std::uint64_t>(seed);
    f.Finish();
    j.Finish();
  }
  {
    StrictReader k = r.Child("ik");
    ReadIkOptions(k, &o.ik);
  }
  {
    StrictReader s = r.Child("solver");
    s.ReadChoice("type", {"ipopt", "rti", "sqp"}, &o.solver_type);
    s.ReadChoice("initial_guess", {"shifted", "cold", "zero_input"}, &o.initial_guess);
    // Structured back-end (rti, sqp).
    s.Read("max_sqp_iterations", &o.sqp.max_iterations, 1, 1000);
    s.Read("rti_iterations", &o.sqp.rti_iterations, 1, 100);
    s.Read("split", &o.sqp.split);
    s.Read("split_max_q_rad", &o.sqp.split_max_q_rad, Positive(10.0));
    s.Read("split_max_dq_radps", &o.sqp.split_max_dq_radps, Positive(1000.0));
    s.Read("tip_second_order", &o.sqp.tip_second_order);
    s.Read("step_tolerance", &o.sqp.step_tolerance, {0.0, 1.0, true, true});
    s.Read("cost_tolerance", &o.sqp.cost_tolerance, {0.0, 1.0, true, true});
    s.ReadChoice("qp", {"riccati", "condensed", "auto"}, &o.sqp.qp_backend);
    s.Read("qp_max_iterations", &o.sqp.qp.max_iterations, 1, 1000);
    s.Read("qp_tolerance", &o.sqp.qp.tolerance, {0.0, 1.0, true, true});
    s.Read("dump_qps_file", &o.sqp.dump_qps_file);
    s.ReadChoice("dead_time", {"shift", "delay_line"}, &o.sqp.dead_time);
    // Ipopt.
    s.Read("tol", &o.solver.tol, {0.0, 1.0, true, true});
    s.Read("acceptable_tol", &o.solver.acceptable_tol, {0.0, 1.0e3, true, false});  // the lab ran 1e2
    s.Read("constr_viol_tol", &o.solver.constr_viol_tol, {0.0, 1.0, true, true});
    s.Read("max_iter", &o.solver.max_iter, 1, 100000);
    s.Read("max_cpu_time_s", &o.solver.max_cpu_time_s, Positive(3600.0));
    s.Read("max_wall_time_s", &o.solver.max_wall_time_s, Positive(3600.0));
    o.sqp.qp.max_wall_time_s = o.solver.max_wall_time_s;  // rti / sqp: per QP
    s.Read("print_level", &o.solver.print_level, 0, 12);
    s.ReadChoice("mu_strategy", {"adaptive", "monotone"}, &o.solver.mu_strategy);
    s.ReadChoice("hessian_approximation", {"exact", "limited-memory"},
                 &o.solver.hessian_approximation);
    s.Read("warm_start_multipliers", &o.solver.warm_start_multipliers);
    s.Read("input_scale_pa", &o.solver.input_scale_pa, Positive(pressure_hi));
    s.Finish();
  }
  r.ReadChoice("fallback", {"plan", "hold"}, &o.fallback);
  if (r.Has("input_delay_s")) {
    const YAML::Node d = r.Raw("input_delay_s");
    double seconds = 0;
    if (d.IsScalar() && d.Scalar() == "valves")
      o.input_delay_s = ValveInputDelay(model, o.pressure_states);
    else if (d.IsScalar() && YAML::convert<double>::decode(d, seconds))
      r.Read("input_delay_s", &o.input_delay_s, NonNegative(10.0));
    else
      r.Fail("input_delay_s", "expected a delay in seconds in [0, 10] or 'valves' (the arm "
                              "file's valve dead time, plus their lag without pressure states)");
  } else if (type == "robust_mpc" || type == "pressure_mpc") {
    o.input_delay_s = ValveInputDelay(model, o.pressure_states);  // their default is `valves`
  }
  {
    StrictReader m = r.Child("model");
    m.Read("residual", &o.residual_file);
    m.Finish();
    if (!o.residual_file.empty()) {
      std::error_code ec;
      if (!std::filesystem::is_regular_file(o.residual_file, ec))
        m.Fail("residual", fmt::format("no residual file '{}' (relative paths are taken from the "
                                       "working directory)",
                                       o.residual_file));
      auto residual = std::make_shared<ResidualModel>(LoadResidualModel(o.residual_file));
      if (residual->nq() != model.nq() || residual->nu() != model.nu())
        m.Fail("residual", fmt::format("'{}' is a residual for nq = {}, nu = {}; the arm has "
                                       "nq = {}, nu = {}",
                                       o.residual_file, residual->nq(), residual->nu(), model.nq(),
                                       model.nu()));
      o.residual = std::move(residual);
    }
  }
  r.Read("linearize_gravity", &o.linearize_gravity);
  r.Read("gravity_fd_step_rad", &o.gravity_fd_step_rad, Positive(0.1));
  r.Read("affine_term", &o.affine_term);
  r.Read("model_actuation_scale", &o.model_actuation_scale, Positive(100.0));
  r.Read("feasibility_tolerance", &o.feasibility_tolerance, Positive(1.0));
  r.Read("capped_feasibility_tolerance", &o.capped_feasibility_tolerance, Positive(1.0));
  r.Finish();
  // Checks that involve two keys, named at the one a user would change.
  if (!(o.input_delay_s < o.horizon * o.period_s))
    r.Fail("input_delay_s", fmt::format("expected a delay shorter than the horizon (horizon · "
                                        "period_s = {:g} s), got {:g} s",
                                        o.horizon * o.period_s, o.input_delay_s));
  if (!(o.solver.acceptable_tol >= o.solver.tol))
    throw ConfigError(source, "solver.acceptable_tol",
                      fmt::format("expected a value ≥ solver.tol ({:g}), got {:g}", o.solver.tol,
                                  o.solver.acceptable_tol));
  if (!o.obstacles.radii.empty() && o.obstacles.radii.size() != o.obstacles.centers.size())
    throw ConfigError(source, "obstacles.radii_m",
                      fmt::format("expected one radius per centre ({} centres), got {}",
                                  o.obstacles.centers.size(), o.obstacles.radii.size()));
  if (o.obstacle_penalty + o.joint_set_slack + o.joint_space > 1)
    throw ConfigError(source, o.joint_set_slack ? "joint_set.enabled" : "obstacles.enabled",
                      "an MPC is one variant: the obstacle penalty (obstacle_mpc), the joint set "
                      "(soft_mpc) and joint space (joint_mpc) do not combine");
  if (!o.sqp.dump_qps_file.empty()) {
    if (o.solver_type == "ipopt")
      throw ConfigError(source, "solver.dump_qps_file",
                        "only the structured back-end (solver.type rti or sqp) solves QPs to dump");
    const std::filesystem::path dir =
        std::filesystem::path(o.sqp.dump_qps_file).parent_path();
    std::error_code ec;
    if (std::filesystem::is_directory(std::filesystem::path(o.sqp.dump_qps_file), ec))
      throw ConfigError(source, "solver.dump_qps_file",
                        fmt::format("expected a file to write, got the directory '{}'",
                                    o.sqp.dump_qps_file));
    if (!dir.empty() && !std::filesystem::is_directory(dir, ec))
      throw ConfigError(source, "solver.dump_qps_file",
                        fmt::format("the directory '{}' of '{}' does not exist", dir.string(),
                                    o.sqp.dump_qps_file));
  }
  o.type = MpcVariantOf(o);
  std::string why;
  if (!o.IsValid(model, &why)) ThrowInvalid(source, why);
  return o;
}

}  // namespace softmpc
