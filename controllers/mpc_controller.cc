#include "controllers/mpc_controller.h"

#include <chrono>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <stdexcept>

#include "controllers/option_reader.h"
#include "model/actuation.h"
#include "model/dynamics.h"
#include "model/kinematics.h"

namespace softmpc {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

bool Accepted(SolveStatus s) { return s == SolveStatus::kSolved || s == SolveStatus::kAcceptable; }

}  // namespace

bool MpcOptions::IsValid(const ArmModel& model, std::string* why) const {
  auto fail = [&](const std::string& s) {
    if (why) *why = s;
    return false;
  };
  if (type != "robust_mpc" && type != "pressure_mpc" && type != "obstacle_mpc" &&
      type != "joint_mpc" && type != "soft_mpc")
    return fail("type must be robust_mpc, pressure_mpc, obstacle_mpc, joint_mpc or soft_mpc");
  if (!(period_s > 0)) return fail("period_s must be > 0");
  if (horizon < 1) return fail("horizon must be ≥ 1");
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
  if (!(soft.quadratic_weight >= 0 && soft.linear_weight >= 0 && soft.smoothing_rad > 0))
    return fail("joint_set weights must be ≥ 0 and smoothing_rad > 0");
  if (soft.start_q.size() != 0 && soft.start_q.size() != model.nq())
    return fail("joint_set.start_q_rad must be empty or have nq entries");
  if (!soft.finder.IsValid(why)) return false;
  if (!ik.IsValid(why)) return false;
  if (!solver.IsValid(why)) return false;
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
  } else if (type == "joint_mpc") {
    o.joint_space = true;
  } else if (type == "soft_mpc") {
    o.joint_set_slack = true;
  } else if (type == "robust_mpc") {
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
  if (type == "robust_mpc" || type == "pressure_mpc") {
    // A tight prior and a slow gain: the first valve transients, read through a loose prior,
    // throw the gain estimate to its bound within 0.3 s (robust_mpc on Bullet: a 12 cm start
    // excursion); a fast gain chases the cross-coupling of a real arm's chambers, which no
    // diagonal gain has, and oscillates (identified arm: path ratio 2.1 and 3.4).
    o.disturbance.initial_force_nm = 0.002;
    o.disturbance.initial_gain = 0.02;
    o.disturbance.process_gain.setConstant(1e-4);
  }
  if (nq == 4) {
    o.constraints.initial_box_q = Eigen::Vector4d(0.004, 0.002, 0.006, 0.006);
    o.constraints.initial_box_dq = Eigen::Vector4d(0.15, 0.15, 0.5, 0.5);
  } else {
    o.constraints.initial_box_q = Eigen::VectorXd::Constant(nq, 0.005);
    o.constraints.initial_box_dq = Eigen::VectorXd::Constant(nq, 0.3);
  }
  return o;
}

MpcOptions LoadMpcOptions(const std::string& type, const ArmModel& model, const YAML::Node& node,
                          const std::string& source) {
  MpcOptions o = DefaultMpcOptions(type, model);
  OptionReader r(node, source);
  std::string file_type = type;
  r.Read("type", &file_type);
  if (file_type != type) r.Fail("type", "expected '" + type + "', got '" + file_type + "'");
  // Physical bounds per key (SI): beyond them a value is a typo, refused at its key.
  const double pressure_hi = 10 * model.p_max();  // Pa
  constexpr double kWeightHi = 1e10;
  r.Read("period_s", &o.period_s, Positive(10.0));
  r.Read("horizon", &o.horizon, 1, 2000);
  {
    OptionReader w = r.Child("weights");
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
    OptionReader c = r.Child("constraints");
    c.Read("du_max_pa", &o.constraints.du_max_pa, Positive(pressure_hi));
    c.ReadChoice("pressure_limits", {"hexagon", "box"}, &o.constraints.pressure_limits);
    c.Read("pressure_box_pa", &o.constraints.pressure_box_pa, Positive(pressure_hi));
    c.ReadChoice("pressure_steps", {"quarter", "all"}, &o.constraints.pressure_steps);
    c.Read("terminal_zero_velocity", &o.constraints.terminal_zero_velocity);
    c.Read("initial_box_q_rad", &o.constraints.initial_box_q, model.nq(), true, NonNegative(10.0));
    c.Read("initial_box_dq_radps", &o.constraints.initial_box_dq, model.nq(), true,
           NonNegative(1e3));
    c.Read("initial_box_pressure_pa", &o.constraints.initial_box_pressure_pa,
           NonNegative(pressure_hi));
    c.Finish();
  }
  {
    OptionReader t = r.Child("tube");
    t.Read("enabled", &o.tube.enabled);
    t.Read("weight_q", &o.tube.weight_q, Positive(kWeightHi));
    t.Read("weight_dq", &o.tube.weight_dq, Positive(kWeightHi));
    t.Read("weight_pressure", &o.tube.weight_pressure, Positive(kWeightHi));
    t.Read("weight_u", &o.tube.weight_u, Positive(kWeightHi));
    t.Read("max_correction_pa", &o.tube.max_correction_pa, NonNegative(pressure_hi));
    OptionReader d = t.Child("dare");
    d.Read("max_doubling_iterations", &o.tube.dare.max_doubling_iterations, 1, 1000);
    d.Read("max_refinement_steps", &o.tube.dare.max_refinement_steps, 0, 100);
    d.Read("max_value_iterations", &o.tube.dare.max_value_iterations, 0, 10000000);
    d.Read("tolerance", &o.tube.dare.tolerance, {0.0, 1.0, true, true});
    d.Finish();
    OptionReader l = t.Child("lag_check");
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
    OptionReader d = r.Child("disturbance");
    d.Read("enabled", &o.disturbance.enabled);
    d.ReadChoice("model", {"generalized_force", "input_gain", "force_and_gain"},
                 &o.disturbance.model);
    d.ReadChoice("input", {"measured", "commanded"}, &o.disturbance.input);
    d.Read("filtered_velocity", &o.disturbance.filtered_velocity);
    d.Read("tip_offset", &o.disturbance.tip_offset);
    d.Read("tip_offset_time_constant_s", &o.disturbance.tip_offset_time_constant_s, Positive(100.0));
    OptionReader pn = d.Child("process_noise");
    pn.Read("q_rad", &o.disturbance.process_q_rad, Positive(10.0));
    pn.Read("dq_radps", &o.disturbance.process_dq_radps, Positive(1e3));
    pn.Read("pressure_pa", &o.disturbance.process_pressure_pa, Positive(1e6));
    // One standard deviation per coordinate, or one number for all of them.
    auto per_coordinate = [&](const char* key, int n, const char* what, const char* symbol,
                              Eigen::VectorXd* out) {
      if (!pn.Has(key)) return;
      YAML::Node f = pn.Raw(key);
      if (f.IsSequence() && static_cast<int>(f.size()) != n)
        pn.Fail(key, "expected one standard deviation per " + std::string(what) + " (" + symbol +
                         " = " + std::to_string(n) + " for this arm) or one number, got " +
                         std::to_string(f.size()) + " entries");
      YAML::Node wrap;
      wrap[key] = f;
      OptionReader(wrap, source, d.Path("process_noise")).Read(key, out, n, true, Positive(10.0));
    };
    per_coordinate("force_nm", model.nq(), "curvature coordinate", "nq",
                   &o.disturbance.process_force_nm);
    per_coordinate("gain", model.nu(), "pseudo-pressure", "nu", &o.disturbance.process_gain);
    pn.Finish();
    OptionReader mn = d.Child("measurement_noise");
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
    OptionReader p = r.Child("pressure_states");
    p.Read("enabled", &o.pressure_states);
    if (p.Has("tau_s") && p.Raw("tau_s").IsScalar() && p.Raw("tau_s").Scalar() == "valves")
      o.pressure_tau_s = ValveLag(model);
    else
      p.Read("tau_s", &o.pressure_tau_s, Positive(10.0));
    p.Finish();
  }
  {
    OptionReader ob = r.Child("obstacles");
    ob.Read("enabled", &o.obstacle_penalty);
    ob.Read("weight", &o.obstacles.weight, NonNegative(kWeightHi));
    ob.Read("sharpness_per_m2", &o.obstacles.sharpness, Positive(1e12));
    ob.Read("terminal", &o.obstacles.terminal);
    ob.Read("radius_m", &o.obstacles.radius, NonNegative(10.0));
    if (ob.Has("radii_m")) {
      Eigen::VectorXd radii;
      ob.Read("radii_m", &radii, -1, false, NonNegative(10.0));
      o.obstacles.radii.assign(radii.data(), radii.data() + radii.size());
    }
    if (ob.Has("centers")) {
      YAML::Node centers = ob.Raw("centers");
      if (!centers.IsSequence()) ob.Fail("centers", "expected a list of [x, y, z] points (m)");
      o.obstacles.centers.clear();
      for (std::size_t i = 0; i < centers.size(); ++i) {
        YAML::Node wrap;
        wrap["c"] = centers[i];
        OptionReader one(wrap, source, ob.Path("centers[" + std::to_string(i) + "]"));
        Eigen::Vector3d c;
        one.Read("c", &c);
        o.obstacles.centers.push_back(c);
      }
    }
    ob.Finish();
  }
  {
    OptionReader j = r.Child("joint_set");
    j.Read("enabled", &o.joint_set_slack);
    j.Read("quadratic_weight", &o.soft.quadratic_weight, NonNegative(kWeightHi));
    j.Read("linear_weight", &o.soft.linear_weight, NonNegative(kWeightHi));
    j.Read("smoothing_rad", &o.soft.smoothing_rad, Positive(10.0));
    j.Read("terminal", &o.soft.terminal);
    if (j.Has("start_q_rad"))
      j.Read("start_q_rad", &o.soft.start_q, -1, false, {-10.0, 10.0});
    if (o.soft.start_q.size() != 0 && o.soft.start_q.size() != model.nq())
      j.Fail("start_q_rad", fmt::format("expected [] or a list of {} numbers, got {}", model.nq(),
                                        o.soft.start_q.size()));
    if (j.Has("targets")) {
      YAML::Node targets = j.Raw("targets");
      if (!targets.IsSequence()) j.Fail("targets", "expected a list of [x, y, z] points (m)");
      o.soft.targets.clear();
      for (std::size_t i = 0; i < targets.size(); ++i) {
        YAML::Node wrap;
        wrap["t"] = targets[i];
        OptionReader one(wrap, source, j.Path("targets[" + std::to_string(i) + "]"));
        Eigen::Vector3d t;
        one.Read("t", &t);
        o.soft.targets.push_back(t);
      }
    }
    OptionReader f = j.Child("finder");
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
    OptionReader k = r.Child("ik");
    k.Read("damping", &o.ik.damping, NonNegative(1e6));
    k.Read("max_iterations", &o.ik.max_iterations, 1, 100000);
    k.Read("tolerance_m", &o.ik.tolerance_m, Positive(1.0));
    k.Read("max_step_rad", &o.ik.max_step_rad, Positive(10.0));
    k.Finish();
  }
  {
    OptionReader s = r.Child("solver");
    s.Read("tol", &o.solver.tol, {0.0, 1.0, true, true});
    s.Read("acceptable_tol", &o.solver.acceptable_tol, {0.0, 1.0, true, true});
    s.Read("constr_viol_tol", &o.solver.constr_viol_tol, {0.0, 1.0, true, true});
    s.Read("max_iter", &o.solver.max_iter, 1, 100000);
    s.Read("max_cpu_time_s", &o.solver.max_cpu_time_s, Positive(3600.0));
    s.Read("max_wall_time_s", &o.solver.max_wall_time_s, Positive(3600.0));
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
  r.Read("linearize_gravity", &o.linearize_gravity);
  r.Read("gravity_fd_step_rad", &o.gravity_fd_step_rad, Positive(0.1));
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
  std::string why;
  if (!o.IsValid(model, &why)) throw ConfigError(source, "<options>", why);
  return o;
}

MpcController::MpcController(const ArmModel& model, const MpcOptions& options)
    : model_(model),
      options_(options),
      data_(model.MakeData()),
      lin_ws_(model, LinearModelOptions{options.pressure_states, options.pressure_tau_s,
                                        options.linearize_gravity, options.gravity_fd_step_rad,
                                        options.disturbance.enabled}),
      limiter_(model, options.constraints.du_max_pa,
               options.constraints.pressure_limits == "box" ? options.constraints.pressure_box_pa
                                                            : 0.0),
      dare_(options.tube.dare),
      tip_data_(model.MakeData()) {
  std::string why;
  if (!options.IsValid(model, &why)) throw std::invalid_argument("MpcOptions: " + why);
  lin_ws_.Allocate(&lm_);
  lin_ws_.Allocate(&lm_a_);
  lin_ws_.Allocate(&lm_b_);
  lin_ws_.Allocate(&lm_c_);
  const int nq = model.nq(), nu = model.nu();
  dims_.horizon = options.horizon;
  dims_.nq = nq;
  dims_.nu = nu;
  dims_.nx = lin_ws_.nx();
  ocp_ = std::make_unique<Ocp>(dims_);
  const auto& w = options.weights;
  if (options.joint_space) {
    joint_term_ = ocp_->Add(std::make_unique<JointTrackingTerm>(
        Eigen::VectorXd::Constant(nq, w.joint), Eigen::VectorXd::Constant(nq, w.joint_terminal)));
  } else {
    tip_term_ = ocp_->Add(std::make_unique<TipTrackingTerm>(
        model, Eigen::Vector3d::Constant(w.tip), Eigen::Vector3d::Constant(w.tip_terminal)));
  }
  if (w.dq > 0)
    ocp_->Add(std::make_unique<VelocityRegularizationTerm>(Eigen::VectorXd::Constant(nq, w.dq)));
  if (w.u > 0)
    ocp_->Add(std::make_unique<InputRegularizationTerm>(Eigen::VectorXd::Constant(nu, w.u)));
  if (w.du > 0) ocp_->Add(std::make_unique<InputRateTerm>(Eigen::VectorXd::Constant(nu, w.du)));
  if (w.initial_q > 0 || w.initial_dq > 0 || (options.pressure_states && w.initial_pressure > 0)) {
    Eigen::VectorXd wi(lin_ws_.nx());
    for (int i = 0; i < wi.size(); ++i)
      wi[i] = i < nq ? w.initial_q : (i < 2 * nq ? w.initial_dq : w.initial_pressure);
    initial_term_ = ocp_->Add(std::make_unique<InitialStateTerm>(wi));
  }
  if (options.obstacle_penalty) {
    obstacle_term_ = ocp_->Add(std::make_unique<ObstacleTerm>(
        model, options.obstacles.weight, options.obstacles.sharpness, options.obstacles.terminal));
    obstacle_term_->centers() = options.obstacles.centers;
  }
  if (options.joint_set_slack) {
    joint_set_term_ = ocp_->Add(std::make_unique<JointSetTerm>(
        options.soft.quadratic_weight, options.soft.linear_weight, options.soft.smoothing_rad,
        options.soft.terminal));
  }
  for (int k = 0; k <= options.horizon; ++k)
    for (int i = 2 * nq; i < dims_.nx; ++i)
      ocp_->variable_scale[dims_.x_offset(k) + i] = options.solver.input_scale_pa;
  for (int k = 0; k < options.horizon; ++k)
    for (int i = 0; i < nu; ++i) ocp_->variable_scale[dims_.u_offset(k) + i] = options.solver.input_scale_pa;
  constraints_ = std::make_unique<MpcConstraintBuilder>(model, dims_, options.constraints);
  solver_ = std::make_unique<IpoptSolver>(options.solver);

  const int nx = dims_.nx;
  Qk_ = Eigen::MatrixXd::Zero(nx, nx);
  for (int i = 0; i < nx; ++i)
    Qk_(i, i) = i < nq ? options.tube.weight_q
                       : (i < 2 * nq ? options.tube.weight_dq : options.tube.weight_pressure);
  Rk_ = Eigen::MatrixXd::Identity(nu, nu) * options.tube.weight_u;
  K_ = Eigen::MatrixXd::Zero(nu, nx);
  P_ = Eigen::MatrixXd::Zero(nx, nx);
  x_meas_.setZero(nx);
  dx_.setZero(nx);
  u_prev_.setZero(nu);
  u_cand_.setZero(nu);
  u_nominal_.setZero(nu);
  q_ik_.setZero(nq);
  plan_u_.setZero(nu, options.horizon);
  // Input delay d = m·T + r.
  delay_steps_ = static_cast<int>(std::floor(options.input_delay_s / options.period_s + 1e-9));
  delay_fraction_s_ = options.input_delay_s - delay_steps_ * options.period_s;
  if (delay_fraction_s_ < 1e-9) delay_fraction_s_ = 0;
  past_.setZero(nu, delay_steps_ + 2);
  Ed_.setZero(nx, options.disturbance.enabled ? nq : 0);
  wd_offset_.setZero(nx);
  input_term_.setZero(nx);
  measured_input_ = options.disturbance.input == "measured" && !options.pressure_states;
  prev_Ad_.setZero(nx, nx);
  prev_Bd_.setZero(nx, nu);
  prev_Ed_.setZero(nx, options.disturbance.enabled ? nq : 0);
  prev_wd_.setZero(nx);
  prev_u_meas_.setZero(nu);
  u_meas_.setZero(nu);
  u_avg_.setZero(nu);
  p_meas_.setZero(model.num_chambers());
  if (options.disturbance.enabled)
    disturbance_ = std::make_unique<DisturbanceEstimator>(nx, nq, nu, options.disturbance);
  G_.setZero(nx, disturbance_ ? disturbance_->num_parameters() : 0);
  tip_offset_enabled_ = options.disturbance.enabled && options.disturbance.tip_offset;
  tip_offset_alpha_ =
      1.0 - std::exp(-options.period_s / options.disturbance.tip_offset_time_constant_s);
  shifted_ref_.points.reserve(options.horizon + 1);
  EdA_.setZero(nx, nu);
  gain_diag_.setOnes(nu);
  lin_ws_.Allocate(&lm_ocp_);
  if (delay_fraction_s_ > 0) {  // else empty: no fractional-delay term (MpcConstraintBuilder)
    B1_ocp_.setZero(nx, nu);
    Bsum_ocp_.setZero(nx, nu);
  }
  if (options.tube.enabled && options.tube.lag_check.enabled && !options.pressure_states) {
    // The valves the prediction leaves out: the arm file's, averaged over the chambers.
    const double tau = ValveLag(model);
    if (tau > 0)
      lag_check_ = std::make_unique<TubeLagCheck>(nx, nu, options.period_s, tau,
                                                  ValveInputDelay(model, true),
                                                  options.tube.lag_check);
  }
  command_.pseudo_pressures.setZero(nu);
  command_.chamber_pressures.setZero(model.num_chambers());
  if (options.joint_set_slack) set_obstacles(options.obstacles.centers);
}

MpcController::~MpcController() = default;

void MpcController::set_obstacles(const std::vector<Eigen::Vector3d>& centers) {
  if (options_.obstacles.radii.size() != centers.size()) options_.obstacles.radii.clear();
  options_.obstacles.centers = centers;
  if (obstacle_term_) obstacle_term_->centers() = centers;
  if (joint_set_term_) {
    std::vector<Sphere> spheres(centers.size());
    for (std::size_t i = 0; i < centers.size(); ++i) {
      spheres[i].center = centers[i];
      spheres[i].radius = options_.obstacles.radii.empty() ? options_.obstacles.radius
                                                           : options_.obstacles.radii[i];
    }
    set_obstacle_spheres(spheres);
  }
}

void MpcController::set_obstacle_spheres(const std::vector<Sphere>& spheres) {
  if (!joint_set_term_) return;
  const int nq = model_.nq();
  const Eigen::VectorXd q_start =
      options_.soft.start_q.size() == nq ? options_.soft.start_q : Eigen::VectorXd::Zero(nq);
  const Eigen::MatrixXd targets =
      TargetConfigurations(model_, options_.soft.targets, q_start, options_.ik);
  JointSet set = FindJointSet(model_, spheres, q_start, targets, options_.soft.finder);
  if (!set.usable())
    throw std::invalid_argument("soft_mpc: the start configuration is inside an obstacle (" +
                                set.Report() + ")");
  set_joint_set(set);
}

void MpcController::set_joint_set(const JointSet& set) {
  if (!joint_set_term_) return;
  if (set.A.cols() != model_.nq() || set.A.rows() != set.b.size())
    throw std::invalid_argument("soft_mpc: joint set A must be rows × nq with b of rows entries");
  joint_set_ = set;
  joint_set_term_->SetSet(set.A, set.b);
}

void MpcController::Reset(const Observation& first) {
  stats_ = ControllerStats();
  have_plan_ = false;
  steps_since_plan_ = 0;
  have_time_ = false;
  warm_ = OcpSolution();
  solution_ = OcpSolution();
  u_prev_.setZero();
  if (first.chamber_pressures.size() == model_.num_chambers() &&
      first.chamber_pressures.allFinite()) {
    Eigen::VectorXd p = first.chamber_pressures.cwiseMax(0.0).cwiseMin(model_.p_max());
    ChamberToPseudo(model_, p, u_prev_);
  }
  limiter_.ProjectAdmissible(u_prev_);
  for (int j = 0; j < past_.cols(); ++j) past_.col(j) = u_prev_;
  q_ik_.setZero();
  if (first.q.size() == model_.nq() && first.q.allFinite()) q_ik_ = first.q;
  command_.pseudo_pressures = u_prev_;
  limiter_.ToChambers(u_prev_, command_.chamber_pressures);
  if (disturbance_) disturbance_->Reset();
  have_prev_model_ = false;
  have_tip_offset_ = false;
  tip_offset_.setZero();
  wd_offset_.setZero();
  tube_scale_ = 1.0;
}

bool MpcController::ObservationValid(const Observation& now) const {
  const int nq = model_.nq();
  if (now.q.size() != nq || now.dq.size() != nq) return false;
  if (!now.q.allFinite() || !now.dq.allFinite() || !std::isfinite(now.time_s)) return false;
  if (options_.pressure_states && (now.chamber_pressures.size() != model_.num_chambers() ||
                                   !now.chamber_pressures.allFinite()))
    return false;
  if (have_time_ && !(now.time_s > last_time_)) return false;  // stale
  return true;
}

void MpcController::Finish(const Eigen::VectorXd& candidate) {
  u_cand_ = candidate;
  stats_.saturated = limiter_.Apply(u_prev_, u_cand_);
  u_prev_ = u_cand_;
  for (int j = static_cast<int>(past_.cols()) - 1; j > 0; --j) past_.col(j) = past_.col(j - 1);
  if (past_.cols() > 0) past_.col(0) = u_prev_;
  command_.pseudo_pressures = u_cand_;
  limiter_.ToChambers(u_cand_, command_.chamber_pressures);
}

void MpcController::Fallback(SolveStatus status) {
  stats_.status = status;
  stats_.fallback = true;
  ++stats_.fallback_count;
  ++steps_since_plan_;
  if (options_.fallback == "plan" && have_plan_ && steps_since_plan_ < options_.horizon) {
    Finish(plan_u_.col(steps_since_plan_));
  } else {
    Finish(u_prev_);
  }
}

void MpcController::WarmStart() {
  const int N = dims_.horizon, nx = dims_.nx, nu = dims_.nu, nz = dims_.num_vars();
  if (warm_.z.size() != nz || !warm_.z.allFinite()) {
    // Cold start (paper): states at the measurement (q̇_N = 0 anyway), inputs at u_prev.
    warm_.z.resize(nz);
    for (int k = 0; k <= N; ++k) warm_.z.segment(dims_.x_offset(k), nx) = x_meas_;
    for (int k = 0; k < N; ++k) warm_.z.segment(dims_.u_offset(k), nu) = u_prev_;
    warm_.has_multipliers = false;
    return;
  }
  // Shift by one step; the last node repeats.
  for (int k = 0; k < N; ++k)
    warm_.z.segment(dims_.x_offset(k), nx) = warm_.z.segment(dims_.x_offset(k + 1), nx);
  for (int k = 0; k + 1 < N; ++k)
    warm_.z.segment(dims_.u_offset(k), nu) = warm_.z.segment(dims_.u_offset(k + 1), nu);
  warm_.z.segment(0, nx) = x_meas_;
  if (warm_.has_multipliers) {
    for (Eigen::VectorXd* v : {&warm_.z_lower_mult, &warm_.z_upper_mult}) {
      for (int k = 0; k < N; ++k)
        v->segment(dims_.x_offset(k), nx) = v->segment(dims_.x_offset(k + 1), nx);
      for (int k = 0; k + 1 < N; ++k)
        v->segment(dims_.u_offset(k), nu) = v->segment(dims_.u_offset(k + 1), nu);
    }
    for (int k = 0; k + 1 < N; ++k)
      warm_.lambda.segment(k * nx, nx) = warm_.lambda.segment((k + 1) * nx, nx);
  }
}

void MpcController::PredictDisturbance(bool model_ok) {
  if (!disturbance_) return;
  if (!model_ok) {
    disturbance_->Invalidate();
    have_prev_model_ = false;
    return;
  }
  if (measured_input_) {
    // Predicted at the next step, with the pressures measured over the period.
    prev_Ad_ = lm_.Ad;
    // The measured pressures already carry the dead time: over the period they act through
    // both pieces of the hold (B_d + B_1 with a fractional delay).
    if (delay_fraction_s_ > 0)
      prev_Bd_ = Bsum_;
    else
      prev_Bd_ = lm_.Bd;
    prev_Ed_ = Ed_;
    prev_wd_ = lm_.wd;
    prev_u_meas_ = u_meas_;
    have_prev_model_ = u_meas_valid_;
    return;
  }
  // Over the coming period the plant receives u_{k−m} (past_ column m, column 0 = the command
  // just sent) and, for the fractional delay r, u_{k−m−1} first.
  const int nq = model_.nq(), nf = options_.disturbance.has_force() ? nq : 0;
  const int ng = options_.disturbance.has_gain() ? model_.nu() : 0;
  input_term_ = lm_.wd;
  input_term_.noalias() += lm_.Bd * past_.col(delay_steps_);
  if (delay_fraction_s_ > 0) input_term_.noalias() += B1_ * past_.col(delay_steps_ + 1);
  if (nf) G_.leftCols(nf) = Ed_;
  if (ng) {
    if (options_.pressure_states) {
      G_.rightCols(ng).noalias() = EdA_ * x_meas_.segment(2 * nq, ng).asDiagonal();
    } else {
      G_.rightCols(ng).noalias() = lm_.Bd * past_.col(delay_steps_).asDiagonal();
      if (delay_fraction_s_ > 0)
        G_.rightCols(ng).noalias() += B1_ * past_.col(delay_steps_ + 1).asDiagonal();
    }
  }
  disturbance_->Predict(lm_.Ad, G_, input_term_);
}

void MpcController::UpdateDisturbance() {
  if (measured_input_) {
    // The input over the last period: the trapezoid of the pseudo-pressures measured at its
    // ends (the valves' lag and dead time are in the measurement, not in d).
    if (have_prev_model_ && u_meas_valid_) {
      input_term_ = prev_wd_;
      u_avg_ = 0.5 * (prev_u_meas_ + u_meas_);
      input_term_.noalias() += prev_Bd_ * u_avg_;
      const int nf = options_.disturbance.has_force() ? model_.nq() : 0;
      const int ng = options_.disturbance.has_gain() ? model_.nu() : 0;
      if (nf) G_.leftCols(nf) = prev_Ed_;
      if (ng) G_.rightCols(ng).noalias() = prev_Bd_ * u_avg_.asDiagonal();
      disturbance_->Predict(prev_Ad_, G_, input_term_);
    } else {
      disturbance_->Invalidate();
    }
  }
  disturbance_->Update(x_meas_);
}

const Command& MpcController::Compute(const Observation& now, const ReferencePreview& ref) {
  const auto t0 = Clock::now();
  stats_.fallback = false;
  stats_.saturated = false;
  stats_.iterations = 0;
  stats_.model_time_s = stats_.discretize_time_s = stats_.dare_time_s = stats_.solver_time_s = 0;
  stats_.active_constraints = 0;
  const int nq = model_.nq(), N = dims_.horizon, nu = dims_.nu;

  if (!ObservationValid(now)) {
    Fallback(SolveStatus::kInvalidInput);
    PredictDisturbance(false);
    stats_.solve_time_s = Seconds(t0, Clock::now());
    return command_;
  }
  have_time_ = true;
  last_time_ = now.time_s;

  // Model update and discretisation at the observed state.
  UpdateModel(model_, data_, now.q, now.dq);
  const auto t1 = Clock::now();
  // Linearise once at the observed state (with gravity's first-order term if configured), then
  // hold over each needed sample time.
  Linearize(model_, data_, lin_ws_, &lm_c_);
  auto discretize = [&](double ts, LinearModel* out) {
    DiscretizeLinearized(lm_c_, ts, lin_ws_, out);
  };
  if (delay_fraction_s_ > 0) {
    // Over a step: [0, r) the older input, [r, T) the newer one (r = delay − m·T).
    const double r = delay_fraction_s_, T = options_.period_s;
    discretize(r, &lm_a_);
    discretize(T - r, &lm_b_);
    lm_.ts = T;
    lm_.Ad.noalias() = lm_b_.Ad * lm_a_.Ad;
    lm_.Bd = lm_b_.Bd;
    B1_.noalias() = lm_b_.Ad * lm_a_.Bd;
    lm_.wd = lm_b_.wd;
    lm_.wd.noalias() += lm_b_.Ad * lm_a_.wd;
    Bsum_ = lm_.Bd + B1_;
    if (disturbance_) {
      Ed_ = lm_b_.Ed;
      Ed_.noalias() += lm_b_.Ad * lm_a_.Ed;
    }
  } else {
    discretize(options_.period_s, &lm_);
    if (disturbance_) Ed_ = lm_.Ed;
  }
  if (disturbance_ && options_.pressure_states) EdA_.noalias() = Ed_ * model_.A();
  const auto t2 = Clock::now();
  stats_.model_time_s = Seconds(t0, t1);
  stats_.discretize_time_s = Seconds(t1, t2);
  x_meas_.head(nq) = now.q;
  x_meas_.segment(nq, nq) = now.dq;
  u_meas_valid_ = now.chamber_pressures.size() == model_.num_chambers() &&
                  now.chamber_pressures.allFinite();
  if (u_meas_valid_) {
    p_meas_ = now.chamber_pressures.cwiseMax(0.0).cwiseMin(model_.p_max());
    ChamberToPseudo(model_, p_meas_, u_meas_);
  }
  if (options_.pressure_states) x_meas_.segment(2 * nq, nu) = u_meas_;
  if (!lm_.Ad.allFinite() || !lm_.Bd.allFinite() || !lm_.wd.allFinite() ||
      (disturbance_ && !Ed_.allFinite())) {
    Fallback(SolveStatus::kNumericalFailure);
    PredictDisturbance(false);
    stats_.solve_time_s = Seconds(t0, Clock::now());
    return command_;
  }
  // Offset-free: correct the disturbance estimate with this measurement, hold d̂ over the
  // horizon in the affine term.
  lm_ocp_.Ad = lm_.Ad;
  lm_ocp_.Bd = lm_.Bd;
  lm_ocp_.wd = lm_.wd;
  lm_ocp_.ts = lm_.ts;
  if (delay_fraction_s_ > 0) {
    B1_ocp_ = B1_;
    Bsum_ocp_ = Bsum_;
  }
  if (disturbance_) {
    UpdateDisturbance();
    if (options_.disturbance.filtered_velocity)
      x_meas_.segment(nq, nq) = disturbance_->state().segment(nq, nq);
    // Hold θ̂ over the horizon: d̂ in the affine term, γ̂ on the inputs (pressure states: on the
    // pressure columns of A_d, as E_d A diag(γ̂)).
    const DisturbanceOptions& dopt = options_.disturbance;
    wd_offset_.setZero();
    if (dopt.has_force()) wd_offset_.noalias() = Ed_ * disturbance_->force();
    lm_ocp_.wd += wd_offset_;
    if (dopt.has_gain()) {
      gain_diag_ = Eigen::VectorXd::Ones(nu) + disturbance_->gain();
      if (options_.pressure_states) {
        lm_ocp_.Ad.middleCols(2 * nq, nu).noalias() +=
            EdA_ * disturbance_->gain().asDiagonal();
      } else {
        lm_ocp_.Bd = lm_.Bd * gain_diag_.asDiagonal();
        if (delay_fraction_s_ > 0) {
          B1_ocp_ = B1_ * gain_diag_.asDiagonal();
          Bsum_ocp_ = lm_ocp_.Bd + B1_ocp_;
        }
      }
    }
  }

  // Reference.
  bool ref_ok = true;
  if (tip_term_) {
    if (tip_offset_enabled_) {
      // Task-space output disturbance: the measured tip minus the model's tip at the estimated
      // q (first-order filtered), taken off the whole preview so that the model's tip aims
      // where the real tip must go.
      if (now.tip.allFinite()) {
        Kinematics(model_, tip_data_, now.q);
        const Eigen::Vector3d raw = now.tip - tip_data_.tip;
        if (raw.allFinite()) {
          if (!have_tip_offset_) {
            tip_offset_ = raw;
            have_tip_offset_ = true;
          } else {
            tip_offset_ += tip_offset_alpha_ * (raw - tip_offset_);
          }
        }
      }
      shifted_ref_.points.resize(ref.points.size());
      for (std::size_t j = 0; j < ref.points.size(); ++j)
        shifted_ref_.points[j] = ref.points[j] - tip_offset_;
      ref_ok = tip_term_->SetReference(shifted_ref_);
    } else {
      ref_ok = tip_term_->SetReference(ref);
    }
  } else if (joint_term_) {
    ref_ok = !ref.points.empty();
    for (int k = 0; ref_ok && k <= N; ++k) {
      const Eigen::Vector3d& r = ref.points[std::min<int>(k, static_cast<int>(ref.points.size()) - 1)];
      if (!r.allFinite()) {
        ref_ok = false;
        break;
      }
      SolveIk(model_, data_, r, options_.ik, q_ik_);
      joint_term_->reference().col(k) = q_ik_;
    }
    if (ref_ok && N >= 1) q_ik_ = joint_term_->reference().col(1);
  }
  if (!ref_ok) {
    Fallback(SolveStatus::kInvalidInput);
    PredictDisturbance(true);
    stats_.solve_time_s = Seconds(t0, Clock::now());
    return command_;
  }

  if (initial_term_) initial_term_->measurement() = x_meas_;
  // Tube gain.
  const auto t3 = Clock::now();
  if (options_.tube.enabled) {
    dare_result_ = dare_.Solve(lm_ocp_.Ad, delay_fraction_s_ > 0 ? Bsum_ocp_ : lm_ocp_.Bd, Qk_,
                               Rk_, &P_, &K_);
    if (!dare_result_.ok() || !K_.allFinite()) K_.setZero();
    tube_scale_ = 1.0;
    if (lag_check_) {
      tube_scale_ = lag_check_->Scale(lm_c_.Ac, lm_c_.Bc, K_);
      K_ *= tube_scale_;
    }
  } else {
    K_.setZero();
  }
  const auto t4 = Clock::now();
  stats_.dare_time_s = Seconds(t3, t4);

  // Constraints, warm start, solve.
  constraints_->Build(lm_ocp_, x_meas_, u_prev_, ocp_.get(), B1_ocp_, delay_steps_, past_);
  WarmStart();
  solution_ = warm_;
  const SolveStatus status = solver_->Solve(*ocp_, &solution_);
  const auto t5 = Clock::now();
  stats_.solver_time_s = Seconds(t4, t5);
  stats_.iterations = solution_.iterations;

  bool accept = Accepted(status);
  const double violation = ocp_->MaxViolation(solution_.z);  // +inf if not finite / wrong size
  if (!accept && (status == SolveStatus::kIterationLimit || status == SolveStatus::kTimeLimit) &&
      options_.capped_feasibility_tolerance > 0) {
    // A capped iterate is a plan only if the solver moved from the warm start: one that made no
    // iteration (or returned the warm start) would freeze the command while reporting no fallback.
    const bool progressed = solution_.iterations > 0 && solution_.z.size() == warm_.z.size() &&
                            (solution_.z - warm_.z).cwiseAbs().maxCoeff() > 0;
    accept = progressed && violation <= options_.capped_feasibility_tolerance;
  }
  if (accept && !(violation <= options_.feasibility_tolerance)) accept = false;
  if (!accept) {
    if (solution_.z.size() != dims_.num_vars() || !solution_.z.allFinite()) warm_ = OcpSolution();
    // A "solved" answer that breaks its constraints is a numerical failure of the back-end.
    Fallback(Accepted(status) ? SolveStatus::kNumericalFailure : status);
    PredictDisturbance(true);
    stats_.solve_time_s = Seconds(t0, Clock::now());
    return command_;
  }
  warm_ = solution_;
  have_plan_ = true;
  steps_since_plan_ = 0;
  for (int k = 0; k < N; ++k) plan_u_.col(k) = solution_.z.segment(dims_.u_offset(k), nu);
  u_nominal_ = plan_u_.col(0);
  // Tube policy u = u_0 + K (x_meas − x_0), the correction limited per entry.
  dx_ = x_meas_ - solution_.z.head(dims_.nx);
  u_cand_.noalias() = K_ * dx_;
  for (int i = 0; i < nu; ++i)
    u_cand_[i] = std::clamp(u_cand_[i], -options_.tube.max_correction_pa, options_.tube.max_correction_pa);
  u_cand_ += u_nominal_;
  stats_.status = status;
  // Active constraints: inequality rows and input bounds within 1e-6 (relative) of a bound.
  {
    const auto& c = ocp_->constraints;
    Eigen::VectorXd& g = constraint_values_;
    if (g.size() != c.num_rows()) g.resize(c.num_rows());  // once: the rows are fixed
    ocp_->ConstraintValues(solution_.z, g);
    int active = 0;
    for (int r = 0; r < c.num_rows(); ++r) {
      if (c.lower[r] == c.upper[r]) continue;
      const double tol = 1e-6 * std::max(1.0, std::max(std::abs(c.lower[r]), std::abs(c.upper[r])));
      if (std::isfinite(c.lower[r]) && g[r] - c.lower[r] <= tol) ++active;
      if (std::isfinite(c.upper[r]) && c.upper[r] - g[r] <= tol) ++active;
    }
    for (int k = 0; k < N; ++k) {
      for (int i = 0; i < nu; ++i) {
        const int j = dims_.u_offset(k) + i;
        const double v = solution_.z[j];
        const double tol = 1e-6 * std::max(1.0, std::abs(v));
        if (std::isfinite(ocp_->z_lower[j]) && v - ocp_->z_lower[j] <= tol) ++active;
        if (std::isfinite(ocp_->z_upper[j]) && ocp_->z_upper[j] - v <= tol) ++active;
      }
    }
    stats_.active_constraints = active;
  }
  Finish(u_cand_);
  PredictDisturbance(true);
  stats_.solve_time_s = Seconds(t0, Clock::now());
  return command_;
}

}  // namespace softmpc
