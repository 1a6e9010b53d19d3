// Plant, sensor and estimator options: IsValid and their YAML readers (on the core's
// StrictReader, so errors name the file and the full key path, e.g. `valves.tau_s`).
#include "plants/options.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <initializer_list>

#include "common/checks.h"
#include "common/config_file.h"
#include "common/strict_reader.h"

namespace softmpc {
namespace {

// Physical upper bounds (SI): beyond them an option is a typo, not a plant.
constexpr double kMaxScale = 100;  // model mismatch factors
constexpr double kMaxTime_s = 10;  // valve time constants, integrator steps

// The options' IsValid, refused at the key its message names (see StrictReader::Invalid).
template <typename T>
void Check(const T& options, const StrictReader& r) {
  std::string why;
  if (!options.IsValid(&why)) r.Invalid(why);
}

// The end of every reader here: the unknown-key check, then the options' IsValid.
template <typename T>
const T& Finished(const T& options, const StrictReader& r) {
  r.Finish();
  Check(options, r);
  return options;
}

MismatchOptions ReadMismatch(StrictReader r) {
  MismatchOptions o;
  r.Read("arm_file", &o.arm_file);
  r.Read("stiffness_scale", &o.stiffness_scale);
  r.Read("damping_scale", &o.damping_scale);
  r.Read("mass_scale", &o.mass_scale);
  r.Read("actuation_scale", &o.actuation_scale);
  return Finished(o, r);
}

ValveOptions ReadValves(StrictReader r) {
  ValveOptions o;
  r.Read("tau_s", &o.tau_s);
  r.Read("dead_time_s", &o.dead_time_s);
  r.Read("scale", &o.scale);
  return Finished(o, r);
}

Obstacle ReadObstacle(StrictReader r) {
  Obstacle o;
  std::string shape;
  r.Read("shape", &shape);
  if (!ObstacleShapeFromName(shape, &o.shape)) {
    r.Fail("shape", UnknownValueMessage(shape, {"sphere", "box", "cylinder", "plate_with_hole"}));
  }
  r.Read("centre_m", DeprecatedAlias{"center_m"}, &o.center);
  if (o.shape != Obstacle::Shape::kBox) r.Read("radius_m", &o.radius_m);
  if (o.shape == Obstacle::Shape::kBox) r.Read("half_extents_m", &o.half_extents_m);
  if (o.shape == Obstacle::Shape::kCylinder || o.shape == Obstacle::Shape::kPlateWithHole)
    r.Read("half_height_m", &o.half_height_m);
  if (o.shape == Obstacle::Shape::kPlateWithHole) r.Read("hole_radius_m", &o.hole_radius_m);
  return Finished(o, r);
}

void ResolveArmFile(const std::filesystem::path& options_file, std::string* arm_file) {
  namespace fs = std::filesystem;
  if (arm_file->empty() || fs::path(*arm_file).is_absolute() || fs::exists(*arm_file)) return;
  fs::path candidate = options_file.parent_path() / *arm_file;
  if (fs::exists(candidate)) *arm_file = candidate.string();
}

}  // namespace

MismatchOptions MismatchOptionsFromYaml(const YAML::Node& node, const std::string& source) {
  return ReadMismatch(StrictReader(node, source, "mismatch"));
}

bool SensorOptions::IsValid(std::string* why) const {
  if (!FiniteNonNegative(rate_hz)) return Fail(why, "rate_hz must be ≥ 0 (0: every step)");
  if (!FiniteNonNegative(position_noise_m)) return Fail(why, "position_noise_m must be ≥ 0");
  if (!FiniteNonNegative(rotation_noise_rad)) return Fail(why, "rotation_noise_rad must be ≥ 0");
  if (!FiniteNonNegative(pressure_noise_pa)) return Fail(why, "pressure_noise_pa must be ≥ 0");
  if (rate_hz > 1e5) return Fail(why, "rate_hz must be ≤ 1e5");
  if (position_noise_m > 1) return Fail(why, "position_noise_m must be ≤ 1 m");
  if (rotation_noise_rad > 3.2) return Fail(why, "rotation_noise_rad must be ≤ π");
  if (pressure_noise_pa > 1e6) return Fail(why, "pressure_noise_pa must be ≤ 1e6 Pa");
  return true;
}

bool MismatchOptions::IsValid(std::string* why) const {
  if (!FinitePositive(stiffness_scale)) return Fail(why, "stiffness_scale must be > 0");
  if (!FiniteNonNegative(damping_scale)) return Fail(why, "damping_scale must be ≥ 0");
  if (!FinitePositive(mass_scale)) return Fail(why, "mass_scale must be > 0");
  if (!FinitePositive(actuation_scale)) return Fail(why, "actuation_scale must be > 0");
  for (double v : {stiffness_scale, damping_scale, mass_scale, actuation_scale}) {
    if (v > kMaxScale)
      return Fail(why, "scales must be ≤ 100 (stiffness, damping, mass, actuation)");
  }
  return true;
}

bool ValveOptions::IsValid(std::string* why) const {
  if (tau_s && !FinitePositive(*tau_s)) return Fail(why, "tau_s must be > 0");
  if (dead_time_s && !FiniteNonNegative(*dead_time_s)) return Fail(why, "dead_time_s must be ≥ 0");
  if (!FinitePositive(scale)) return Fail(why, "scale must be > 0");
  if (scale > kMaxScale) return Fail(why, "scale must be ≤ 100 (lag and dead time times this)");
  if (tau_s && *tau_s > kMaxTime_s) return Fail(why, "tau_s must be ≤ 10 s");
  if (dead_time_s && *dead_time_s > kMaxTime_s) return Fail(why, "dead_time_s must be ≤ 10 s");
  return true;
}

bool CvodePlantOptions::IsValid(std::string* why) const {
  if (!FinitePositive(rtol) || rtol >= 1) return Fail(why, "rtol must be in (0, 1)");
  if (!FinitePositive(atol)) return Fail(why, "atol must be > 0");
  if (!FinitePositive(atol_pa)) return Fail(why, "atol_pa must be > 0");
  if (max_steps <= 0) return Fail(why, "max_steps must be > 0");
  if (!FiniteNonNegative(max_step_s)) return Fail(why, "max_step_s must be ≥ 0");
  if (max_steps > 100000000) return Fail(why, "max_steps must be ≤ 1e8");
  if (max_step_s > kMaxTime_s) return Fail(why, "max_step_s must be ≤ 10 s");
  return mismatch.IsValid(why) && valves.IsValid(why) && sensor.IsValid(why);
}

bool BulletPlantOptions::IsValid(std::string* why) const {
  if (links_per_segment < 1) return Fail(why, "links_per_segment must be ≥ 1");
  if (!FinitePositive(substep_s)) return Fail(why, "substep_s must be > 0");
  if (!FinitePositive(twist_stiffness_ratio)) return Fail(why, "twist_stiffness_ratio must be > 0");
  if (!FiniteNonNegative(twist_damping_ratio)) return Fail(why, "twist_damping_ratio must be ≥ 0");
  if (damping_update_substeps < 1) return Fail(why, "damping_update_substeps must be ≥ 1");
  if (solver_iterations < 1) return Fail(why, "solver_iterations must be ≥ 1");
  if (!FinitePositive(obstacle_margin_m)) return Fail(why, "obstacle_margin_m must be > 0");
  if (links_per_segment > 1000) return Fail(why, "links_per_segment must be ≤ 1000");
  if (substep_s > 1) return Fail(why, "substep_s must be ≤ 1 s");
  if (solver_iterations > 100000) return Fail(why, "solver_iterations must be ≤ 1e5");
  if (damping_update_substeps > 1000000) return Fail(why, "damping_update_substeps must be ≤ 1e6");
  if (obstacle_margin_m > 1) return Fail(why, "obstacle_margin_m must be ≤ 1 m");
  if (twist_stiffness_ratio > 1e3 || twist_damping_ratio > 1e3)
    return Fail(why, "twist ratios must be ≤ 1e3");
  for (size_t i = 0; i < obstacles.size(); ++i) {
    if (!obstacles[i].IsValid(why)) {
      if (why) *why = "obstacles[" + std::to_string(i) + "]: " + *why;
      return false;
    }
  }
  return mismatch.IsValid(why) && valves.IsValid(why) && sensor.IsValid(why);
}

namespace {
bool AllFiniteIn(const Eigen::VectorXd& v, double lo, double hi, bool open_lo) {
  for (int i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i]) || v[i] > hi || v[i] < lo || (open_lo && v[i] == lo)) return false;
  }
  return true;
}
}  // namespace

bool TwinDisturbanceOptions::IsValid(std::string* why) const {
  if (std_nm.size() != correlation_time_s.size())
    return Fail(why, "std_nm must have as many entries as correlation_time_s");
  if (!AllFiniteIn(std_nm, 0, 100, false)) return Fail(why, "std_nm must be in [0, 100] N m");
  if (!AllFiniteIn(correlation_time_s, 0, 1000, true))
    return Fail(why, "correlation_time_s must be in (0, 1000] s");
  if (!FinitePositive(step_s) || step_s > 10) return Fail(why, "step_s must be in (0, 10] s");
  return true;
}

bool TwinDampingOptions::IsValid(std::string* why) const {
  if (!FinitePositive(scale) || scale > 100) return Fail(why, "damping.scale must be in (0, 100]");
  return true;
}

bool TwinArmVariationOptions::IsValid(std::string* why) const {
  if (!AllFiniteIn(stiffness_log_std, 0, 1, false))
    return Fail(why, "arm_variation.stiffness_log_std must be in [0, 1]");
  return true;
}

bool TwinValveResponseOptions::IsValid(std::string* why) const {
  const Eigen::Index n = tau_s.size();
  for (const Eigen::VectorXd* v :
       {&dead_time_s, &overshoot, &overshoot_time_s, &gain, &saturation_pa})
    if (v->size() != n)
      return Fail(why, "tau_s must have as many entries as every other valve list");
  if (!AllFiniteIn(tau_s, 0, kMaxTime_s, true)) return Fail(why, "tau_s must be in (0, 10] s");
  if (!AllFiniteIn(dead_time_s, 0, kMaxTime_s, false))
    return Fail(why, "dead_time_s must be in [0, 10] s");
  if (!AllFiniteIn(overshoot, -0.9, 10, false)) return Fail(why, "overshoot must be in [-0.9, 10]");
  if (!AllFiniteIn(overshoot_time_s, 0, kMaxTime_s, true))
    return Fail(why, "overshoot_time_s must be in (0, 10] s");
  if (!AllFiniteIn(gain, 0, 10, true)) return Fail(why, "gain must be in (0, 10]");
  if (!AllFiniteIn(saturation_pa, 0, 1e7, true))
    return Fail(why, "saturation_pa must be in (0, 1e7] Pa");
  return true;
}

bool TwinMeasurementOptions::IsValid(std::string* why) const {
  if (!AllFiniteIn(q_noise_rad, 0, 1, false)) return Fail(why, "q_noise_rad must be in [0, 1] rad");
  if (tip_offset.enabled) {
    const Eigen::Index f = tip_offset.x_m.size();
    if (f < 1 || tip_offset.y_m.size() != f || tip_offset.z_m.size() != f)
      return Fail(why, "tip_offset.x_m, y_m and z_m must have one coefficient per feature each");
    for (const Eigen::VectorXd* v : {&tip_offset.x_m, &tip_offset.y_m, &tip_offset.z_m})
      if (!AllFiniteIn(*v, -10, 10, false))
        return Fail(why, "tip_offset coefficients must be in [-10, 10] m");
    if (tip_offset.std_m.size() != 3 || tip_offset.correlation_time_s.size() != 3)
      return Fail(why, "tip_offset.std_m and correlation_time_s must have 3 entries (x, y, z)");
    if (!AllFiniteIn(tip_offset.std_m, 0, 1, false))
      return Fail(why, "tip_offset.std_m must be in [0, 1] m");
    if (!AllFiniteIn(tip_offset.correlation_time_s, 0, 1000, true))
      return Fail(why, "tip_offset.correlation_time_s must be in (0, 1000] s");
  }
  if (!FiniteNonNegative(latency_s) || latency_s > 1)
    return Fail(why, "latency_s must be in [0, 1] s");
  if (!FiniteNonNegative(dropout_rate_hz) || dropout_rate_hz > 1000)
    return Fail(why, "dropout_rate_hz must be in [0, 1000]");
  if (!FiniteNonNegative(dropout_mean_s) || dropout_mean_s > 10)
    return Fail(why, "dropout_mean_s must be in [0, 10] s");
  if (!FiniteNonNegative(velocity_interval_s) || velocity_interval_s > 1)
    return Fail(why, "velocity_interval_s must be in [0, 1] s");
  return true;
}

bool TwinResidualOptions::IsValid(std::string* why) const {
  if (enabled && file.empty()) return Fail(why, "residual.file must name a residual file when enabled");
  return true;
}

bool TwinPlantOptions::IsValid(std::string* why) const {
  return cvode.IsValid(why) && damping.IsValid(why) && arm_variation.IsValid(why) &&
         disturbance.IsValid(why) &&
         residual.IsValid(why) &&
         valve_response.IsValid(why) && measurement.IsValid(why);
}

bool EstimatorOptions::IsValid(std::string* why) const {
  if (!FinitePositive(derivative_cutoff_hz)) return Fail(why, "derivative_cutoff_hz must be > 0");
  if (derivative_cutoff_hz > 1e5) return Fail(why, "derivative_cutoff_hz must be ≤ 1e5");
  return true;
}

SensorOptions SensorOptionsFromYaml(const YAML::Node& node, const std::string& source,
                                    const std::string& key) {
  SensorOptions o;
  StrictReader r(node, source, key);
  r.Read("rate_hz", DeprecatedAlias{"rate_Hz"}, &o.rate_hz);
  r.Read("position_noise_m", &o.position_noise_m);
  r.Read("rotation_noise_rad", &o.rotation_noise_rad);
  r.Read("pressure_noise_pa", DeprecatedAlias{"pressure_noise_Pa"}, &o.pressure_noise_pa);
  r.Read("seed", &o.seed);
  return Finished(o, r);
}

namespace {

// The keys both plants take (mismatch, valves, sensor), read after the plant's own; then the
// unknown-key check and the options' IsValid.
template <typename PlantOptions>
void ReadSharedPlantKeys(StrictReader* r, const std::string& source, PlantOptions* o) {
  o->mismatch = ReadMismatch(r->Child("mismatch"));
  o->valves = ReadValves(r->Child("valves"));
  o->sensor = SensorOptionsFromYaml(r->Raw("sensor"), source);
  Finished(*o, *r);
}

// The cvode plant's own keys (the twin takes them too).
void ReadCvodeKeys(StrictReader* r, CvodePlantOptions* o) {
  r->Read("rtol", &o->rtol);
  r->Read("atol", &o->atol);
  r->Read("atol_pa", DeprecatedAlias{"atol_Pa"}, &o->atol_pa);
  r->Read("max_steps", &o->max_steps);
  r->Read("max_step_s", &o->max_step_s);
}

TwinDampingOptions ReadTwinDamping(StrictReader r) {
  TwinDampingOptions o;
  r.Read("enabled", &o.enabled);
  r.Read("scale", &o.scale);
  return Finished(o, r);
}

TwinArmVariationOptions ReadTwinArmVariation(StrictReader r) {
  TwinArmVariationOptions o;
  r.Read("enabled", &o.enabled);
  r.Read("stiffness_log_std", &o.stiffness_log_std);
  return Finished(o, r);
}

TwinDisturbanceOptions ReadTwinDisturbance(StrictReader r) {
  TwinDisturbanceOptions o;
  r.Read("enabled", &o.enabled);
  r.Read("std_nm", &o.std_nm);
  r.Read("correlation_time_s", &o.correlation_time_s);
  r.Read("step_s", &o.step_s);
  return Finished(o, r);
}

TwinResidualOptions ReadTwinResidual(StrictReader r) {
  TwinResidualOptions o;
  r.Read("enabled", &o.enabled);
  r.Read("file", &o.file);
  return Finished(o, r);
}

TwinValveResponseOptions ReadTwinValveResponse(StrictReader r) {
  TwinValveResponseOptions o;
  r.Read("enabled", &o.enabled);
  r.Read("tau_s", &o.tau_s);
  r.Read("dead_time_s", &o.dead_time_s);
  r.Read("overshoot", &o.overshoot);
  r.Read("overshoot_time_s", &o.overshoot_time_s);
  r.Read("gain", &o.gain);
  r.Read("saturation_pa", &o.saturation_pa);
  return Finished(o, r);
}

TwinMeasurementOptions ReadTwinMeasurement(StrictReader r) {
  TwinMeasurementOptions o;
  r.Read("enabled", &o.enabled);
  r.Read("q_noise_rad", &o.q_noise_rad);
  r.Read("latency_s", &o.latency_s);
  r.Read("dropout_rate_hz", &o.dropout_rate_hz);
  r.Read("dropout_mean_s", &o.dropout_mean_s);
  {
    StrictReader t = r.Child("tip_offset");
    t.Read("enabled", &o.tip_offset.enabled);
    t.Read("x_m", &o.tip_offset.x_m);
    t.Read("y_m", &o.tip_offset.y_m);
    t.Read("z_m", &o.tip_offset.z_m);
    t.Read("std_m", &o.tip_offset.std_m);
    t.Read("correlation_time_s", &o.tip_offset.correlation_time_s);
    t.Finish();  // checked with the rest, in TwinMeasurementOptions::IsValid
  }
  r.Read("tip_connector", &o.tip_connector);
  r.Read("tip_from_markers", &o.tip_from_markers);
  r.Read("velocity_interval_s", &o.velocity_interval_s);
  return Finished(o, r);
}

}  // namespace

CvodePlantOptions CvodePlantOptionsFromYaml(const YAML::Node& node, const std::string& source) {
  CvodePlantOptions o;
  StrictReader r(node, source);
  ReadCvodeKeys(&r, &o);
  ReadSharedPlantKeys(&r, source, &o);
  return o;
}

TwinPlantOptions TwinPlantOptionsFromYaml(const YAML::Node& node, const std::string& source) {
  TwinPlantOptions o;
  StrictReader r(node, source);
  ReadCvodeKeys(&r, &o.cvode);
  o.damping = ReadTwinDamping(r.Child("damping"));
  o.arm_variation = ReadTwinArmVariation(r.Child("arm_variation"));
  o.disturbance = ReadTwinDisturbance(r.Child("disturbance"));
  o.residual = ReadTwinResidual(r.Child("residual"));
  o.valve_response = ReadTwinValveResponse(r.Child("valve_response"));
  o.measurement = ReadTwinMeasurement(r.Child("measurement"));
  ReadSharedPlantKeys(&r, source, &o.cvode);
  return o;
}

BulletPlantOptions BulletPlantOptionsFromYaml(const YAML::Node& node, const std::string& source) {
  BulletPlantOptions o;
  StrictReader r(node, source);
  r.Read("links_per_segment", &o.links_per_segment);
  r.Read("substep_s", &o.substep_s);
  r.Read("twist_stiffness_ratio", &o.twist_stiffness_ratio);
  r.Read("twist_damping_ratio", &o.twist_damping_ratio);
  r.Read("damping_update_substeps", &o.damping_update_substeps);
  r.Read("solver_iterations", &o.solver_iterations);
  r.Read("obstacle_margin_m", &o.obstacle_margin_m);
  const std::size_t obstacles = r.ListSize("obstacles", "a list");
  for (std::size_t i = 0; i < obstacles; ++i)
    o.obstacles.push_back(ReadObstacle(r.Entry("obstacles", i)));
  ReadSharedPlantKeys(&r, source, &o);
  return o;
}

EstimatorOptions EstimatorOptionsFromYaml(const YAML::Node& node, const std::string& source) {
  EstimatorOptions o;
  StrictReader r(node, source);
  r.Read("derivative_cutoff_hz", DeprecatedAlias{"derivative_cutoff_Hz"}, &o.derivative_cutoff_hz);
  std::string velocity = "steps";
  r.ReadChoice("velocity", {"steps", "frames"}, &velocity);
  o.velocity = velocity == "frames" ? EstimatorOptions::Velocity::kFrames
                                    : EstimatorOptions::Velocity::kSteps;
  return Finished(o, r);
}

YAML::Node LoadPlantOptionsYaml(const std::filesystem::path& file) {
  YAML::Node node = LoadYamlFile(file);
  // Looked at through a const view, which adds no keys. Only scalar file names are resolved
  // (mismatch.arm_file, the twin's residual.file); anything else is left for the reader to refuse.
  const YAML::Node& view = node;
  if (!node.IsMap()) return node;
  for (const auto& [section, key] : kPlantFileKeys) {
    if (!view[section] || !view[section].IsMap()) continue;
    const YAML::Node given = view[section][key];
    if (!given || !given.IsScalar()) continue;
    std::string name = given.as<std::string>();
    ResolveArmFile(file, &name);
    if (name != given.as<std::string>()) node[section][key] = name;
  }
  return node;
}

CvodePlantOptions LoadCvodePlantOptions(const std::filesystem::path& file) {
  return CvodePlantOptionsFromYaml(LoadPlantOptionsYaml(file), file.string());
}

BulletPlantOptions LoadBulletPlantOptions(const std::filesystem::path& file) {
  return BulletPlantOptionsFromYaml(LoadPlantOptionsYaml(file), file.string());
}

EstimatorOptions LoadEstimatorOptions(const std::filesystem::path& file) {
  return EstimatorOptionsFromYaml(LoadYamlFile(file), file.string());
}

}  // namespace softmpc
