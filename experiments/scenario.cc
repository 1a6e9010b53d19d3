// Scenario documents: ParseScenario and its parts (components, obstacles, faults, delay,
// monitor, physical bounds), ScenarioToJson and ScenarioHash. Paths are found in
// scenario_paths.cc, the reference in reference_io.cc, overrides in scenario_overrides.cc,
// suites in suite_config.cc.
#include "experiments/scenario.h"

#include <fmt/core.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <set>

#include "common/config_file.h"
#include "common/json_reader.h"
#include "experiments/output.h"
#include "experiments/scenario_internal.h"
#include "plants/options.h"
#if SOFTMPC_HAVE_IDENTIFICATION
#include "identification/log.h"
#endif

namespace softmpc {

namespace fs = std::filesystem;
using nlohmann::json;
using scenario_internal::CheckName;
using scenario_internal::kScenarioKeys;
using scenario_internal::NotFound;
using scenario_internal::ParseReference;
using scenario_internal::ReferenceToJson;
using scenario_internal::ResolvePath;
using scenario_internal::Vec;

const char* DelayModelName(DelayModel model) {
  switch (model) {
    case DelayModel::kNone:
      return "none";
    case DelayModel::kFixed:
      return "fixed";
    case DelayModel::kMeasured:
      return "measured";
  }
  return "?";
}

namespace scenario_internal {

// Letters, digits, '-', '_' and '.', so names can be directory names and CSV fields.
void CheckName(const JsonReader& r, const std::string& name, const std::string& path) {
  if (name.empty()) r.Fail(path, "must not be empty");
  for (char c : name) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.')) {
      r.Fail(path, fmt::format("'{}' may contain only letters, digits, '-', '_' and '.'", name));
    }
  }
  if (name.find("__") != std::string::npos)
    r.Fail(path, fmt::format("'{}' must not contain '__'", name));
  if (name[0] == '.') r.Fail(path, fmt::format("'{}' must not start with '.'", name));
  if (name.size() > 60) r.Fail(path, fmt::format("'{}' is longer than 60 characters", name));
}

const std::set<std::string> kScenarioKeys{
    "name",       "arm",      "plant", "estimator", "controller", "reference", "obstacles",
    "duration_s", "settle_s", "seed",  "delay",     "initial",    "metrics",   "faults",
    "monitor", "sweep"};

}  // namespace scenario_internal

namespace {

std::uint64_t Fnv1a(const std::string& text, std::uint64_t h = 1469598103934665603ULL) {
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return h;
}

ComponentSpec ParseComponent(const JsonReader& r, const json& node, const std::string& path,
                             const std::set<std::string>& extra_keys) {
  std::set<std::string> keys{"type", "name", "options"};
  keys.insert(extra_keys.begin(), extra_keys.end());
  r.CheckKeys(node, path, keys);
  ComponentSpec c;
  c.type = r.String(r.Require(node, path, "type"), r.Join(path, "type"));
  CheckName(r, c.type, r.Join(path, "type"));
  c.name = r.Has(node, "name") ? r.String(node.at("name"), r.Join(path, "name")) : c.type;
  CheckName(r, c.name, r.Join(path, "name"));
  if (r.Has(node, "options")) {
    c.options = node.at("options");
    if (!c.options.is_object()) r.Fail(r.Join(path, "options"), "expected a mapping");
  }
  return c;
}

json ComponentToJson(const ComponentSpec& c) {
  return json{{"type", c.type}, {"name", c.name}, {"options", c.options}};
}

// Physical bounds (SI): beyond them a value is a typo, not an experiment on a soft arm.
constexpr double kMaxDistance_m = 10;  // reference geometry, obstacles
constexpr double kMaxTime_s = 1e7;     // periods, holds, settle, start (~116 days)
constexpr double kMaxRate_hz = 1e4;    // control rate
constexpr double kMaxDelay_s = 10;     // fixed compute delay
constexpr double kMaxTurns = 1e6;

}  // namespace

Obstacle ParseObstacle(const JsonReader& r, const json& node, const std::string& p) {
  Obstacle o;
  if (node.is_object() && node.contains("shape")) {
    const std::string name = r.String(node.at("shape"), r.Join(p, "shape"));
    if (!ObstacleShapeFromName(name, &o.shape))
      r.Fail(r.Join(p, "shape"), fmt::format("unknown shape '{}' (expected one of: sphere, box, "
                                              "cylinder, plate_with_hole)", name));
  }
  using Shape = Obstacle::Shape;
  switch (o.shape) {
    case Shape::kSphere:
      r.CheckKeys(node, p, {"shape", "centre_m", "radius_m"});
      break;
    case Shape::kBox:
      r.CheckKeys(node, p, {"shape", "centre_m", "half_extents_m"});
      break;
    case Shape::kCylinder:
      r.CheckKeys(node, p, {"shape", "centre_m", "radius_m", "half_height_m"});
      break;
    case Shape::kPlateWithHole:
      r.CheckKeys(node, p, {"shape", "centre_m", "radius_m", "hole_radius_m", "half_height_m"});
      break;
  }
  auto positive = [&](const char* key) { return r.Positive(r.Require(node, p, key), r.Join(p, key)); };
  o.center = r.Vector3(r.Require(node, p, "centre_m"), r.Join(p, "centre_m"));
  if (o.shape != Shape::kBox) o.radius_m = positive("radius_m");
  if (o.shape == Shape::kBox) {
    o.half_extents_m = r.Vector3(r.Require(node, p, "half_extents_m"), r.Join(p, "half_extents_m"));
    if ((o.half_extents_m.array() <= 0).any())
      r.Fail(r.Join(p, "half_extents_m"), "every half extent must be > 0 m");
  }
  if (o.shape == Shape::kCylinder || o.shape == Shape::kPlateWithHole)
    o.half_height_m = positive("half_height_m");
  if (o.shape == Shape::kPlateWithHole) {
    o.hole_radius_m = positive("hole_radius_m");
    if (!(o.hole_radius_m < o.radius_m))
      r.Fail(r.Join(p, "hole_radius_m"), fmt::format("must be < radius_m ({} m), got {} m",
                                                     o.radius_m, o.hole_radius_m));
  }
  return o;
}

namespace {

void CheckPhysicalBounds(const JsonReader& r, const Scenario& s) {
  auto at_most = [&](double v, double max, const std::string& path, const char* unit) {
    if (std::abs(v) > max) {
      r.Fail(path,
             fmt::format("implausible: {} {} (at most {} {} in magnitude)", v, unit, max, unit));
    }
  };
  auto vec = [&](const Eigen::Vector3d& v, const std::string& path) {
    for (int i = 0; i < 3; ++i) at_most(v[i], kMaxDistance_m, JsonReader::Index(path, i), "m");
  };
  at_most(s.control_rate_hz, kMaxRate_hz, "controller.rate_hz", "Hz");
  const ReferenceSpec& ref = s.reference;
  switch (ref.type) {
    case ReferenceType::kCircle:
    case ReferenceType::kSquare:
    case ReferenceType::kFigure8:
      vec(ref.centre_m, "reference.centre_m");
      at_most(ref.period_s, kMaxTime_s, "reference.period_s", "s");
      at_most(ref.turns, kMaxTurns, "reference.turns", "turns");
      at_most(ref.radius_m, kMaxDistance_m, "reference.radius_m", "m");
      at_most(ref.side_m, kMaxDistance_m, "reference.side_m", "m");
      at_most(ref.width_m, kMaxDistance_m, "reference.width_m", "m");
      at_most(ref.height_m, kMaxDistance_m, "reference.height_m", "m");
      break;
    case ReferenceType::kSteps:
      for (std::size_t i = 0; i < ref.points.size(); ++i)
        vec(ref.points[i], JsonReader::Index("reference.points", i));
      at_most(ref.hold_s, kMaxTime_s, "reference.hold_s", "s");
      break;
    case ReferenceType::kHold:
      vec(ref.point, "reference.point");
      break;
    case ReferenceType::kRecorded:
      if (ref.table) {
        for (std::size_t i = 0; i < ref.table->time_s.size(); ++i) {
          for (int c = 0; c < 3; ++c) {
            if (std::abs(ref.table->points_m[i][c]) > kMaxDistance_m)
              r.Fail("reference.file",
                     fmt::format("{}: row {}: column '{}': implausible: {} m (at most {} m in "
                                 "magnitude)",
                                 ref.file, i + 1, ref.columns[c], ref.table->points_m[i][c],
                                 kMaxDistance_m));
          }
          if (std::abs(ref.table->time_s[i]) > kMaxTime_s)
            r.Fail("reference.file",
                   fmt::format("{}: row {}: column '{}': implausible: {} s (at most {} s in "
                               "magnitude)",
                               ref.file, i + 1, ref.time_column, ref.table->time_s[i], kMaxTime_s));
        }
      }
      break;
  }
  at_most(ref.start_s, kMaxTime_s, "reference.start_s", "s");
  for (std::size_t i = 0; i < s.obstacles.size(); ++i) {
    const std::string p = JsonReader::Index("obstacles", i);
    const Obstacle& o = s.obstacles[i];
    vec(o.center, p + ".centre_m");
    at_most(o.radius_m, kMaxDistance_m, p + ".radius_m", "m");
    at_most(o.half_height_m, kMaxDistance_m, p + ".half_height_m", "m");
    at_most(o.hole_radius_m, kMaxDistance_m, p + ".hole_radius_m", "m");
    vec(o.half_extents_m, p + ".half_extents_m");
  }
  at_most(s.settle_s, kMaxTime_s, "settle_s", "s");
  at_most(s.delay.fixed_s, kMaxDelay_s, "delay.fixed_s", "s");
  at_most(s.metrics_max_lag_s, kMaxTime_s, "metrics.max_lag_s", "s");
}

std::vector<FaultSpec> ParseFaults(const JsonReader& r, const json& node) {
  if (!node.is_array()) r.Fail("faults", "expected a list of {type, start_s, duration_s, ...}");
  std::vector<FaultSpec> out;
  for (std::size_t i = 0; i < node.size(); ++i) {
    const std::string p = JsonReader::Index("faults", i);
    const json& f = node[i];
    if (!f.is_object()) r.Fail(p, "expected a mapping");
    const std::string type =
        r.Choice(r.Require(f, p, "type"), JsonReader::Join(p, "type"),
                 {"mocap_dropout", "nan_frames", "outlier_frames", "stale_estimator", "stuck_valve",
                  "leaking_valve", "pressure_bias"});
    FaultSpec s;
    std::set<std::string> keys{"type", "start_s", "duration_s"};
    bool chamber = false;
    if (type == "mocap_dropout") s.type = FaultType::kMocapDropout;
    if (type == "nan_frames") s.type = FaultType::kNanFrames;
    if (type == "outlier_frames") {
      s.type = FaultType::kOutlierFrames;
      keys.insert("offset_m");
    }
    if (type == "stale_estimator") s.type = FaultType::kStaleEstimator;
    if (type == "stuck_valve") {
      s.type = FaultType::kStuckValve;
      chamber = true;
    }
    if (type == "leaking_valve") {
      s.type = FaultType::kLeakingValve;
      chamber = true;
      keys.insert("leak_fraction");
    }
    if (type == "pressure_bias") {
      s.type = FaultType::kPressureBias;
      chamber = true;
      keys.insert("bias_pa");
    }
    if (chamber) keys.insert("chamber");
    r.CheckKeys(f, p, keys);
    auto key = [&](const char* k) { return JsonReader::Join(p, k); };
    if (r.Has(f, "start_s")) s.start_s = r.NonNegative(f.at("start_s"), key("start_s"));
    if (r.Has(f, "duration_s")) s.duration_s = r.Positive(f.at("duration_s"), key("duration_s"));
    if (chamber) {
      const std::int64_t c = r.Integer(r.Require(f, p, "chamber"), key("chamber"));
      if (c < 0 || c > 59) r.Fail(key("chamber"), "must be a chamber index in [0, 59]");
      s.chamber = static_cast<int>(c);
    }
    if (s.type == FaultType::kOutlierFrames) {
      s.offset_m = r.Number(r.Require(f, p, "offset_m"), key("offset_m"));
      if (std::abs(s.offset_m) > 10) r.Fail(key("offset_m"), "implausible: more than 10 m");
    }
    if (s.type == FaultType::kLeakingValve) {
      s.leak_fraction = r.Number(r.Require(f, p, "leak_fraction"), key("leak_fraction"));
      if (!(s.leak_fraction >= 0 && s.leak_fraction <= 1))
        r.Fail(key("leak_fraction"), "must be in [0, 1]");
    }
    if (s.type == FaultType::kPressureBias) {
      s.bias_pa = r.Number(r.Require(f, p, "bias_pa"), key("bias_pa"));
      if (std::abs(s.bias_pa) > 1e6) r.Fail(key("bias_pa"), "implausible: more than 1e6 Pa");
    }
    out.push_back(s);
  }
  return out;
}

json FaultsToJson(const std::vector<FaultSpec>& faults) {
  json a = json::array();
  for (const auto& f : faults) {
    json j{{"type", FaultTypeName(f.type)}, {"start_s", f.start_s}};
    if (std::isfinite(f.duration_s)) j["duration_s"] = f.duration_s;
    if (f.chamber >= 0) j["chamber"] = f.chamber;
    if (f.type == FaultType::kOutlierFrames) j["offset_m"] = f.offset_m;
    if (f.type == FaultType::kLeakingValve) j["leak_fraction"] = f.leak_fraction;
    if (f.type == FaultType::kPressureBias) j["bias_pa"] = f.bias_pa;
    a.push_back(j);
  }
  return a;
}

// initial: {from_log: F}: the log found like the arm file, its first row read through
// identification's ReadLog (lab or softmpc format, converted to SI and our θy sign).
void ParseInitialFromLog(const JsonReader& r, const json& node, const std::string& source,
                         const PathResolver& resolve, bool check_files, Scenario* s) {
  r.CheckKeys(node, "initial", {"from_log"});
  const std::string given = r.String(r.Require(node, "initial", "from_log"), "initial.from_log");
  if (given.empty()) r.Fail("initial.from_log", "must not be empty");
  s->initial = InitialState::kFromLog;
  s->initial_log = ResolvePath(given, source, resolve);
  std::error_code ec;
  if (!fs::is_regular_file(s->initial_log, ec)) {
    if (check_files) r.Fail("initial.from_log", NotFound("log", given, source));
    return;
  }
#if SOFTMPC_HAVE_IDENTIFICATION
  TimeSeriesLog log;
  try {
    log = ReadLog(s->initial_log);
  } catch (const std::exception& e) {
    r.Fail("initial.from_log", e.what());
  }
  if (!log.has_q())
    r.Fail("initial.from_log",
           fmt::format("{}: the log has no curvature (q) columns to start from", s->initial_log));
  s->initial_q_rad = log.q.row(0).transpose();
  s->initial_p_pa = (log.has_p_meas() ? log.p_meas : log.p_cmd).row(0).transpose();
#else
  r.Fail("initial.from_log", "this build of softmpc has no log reader (identification/)");
#endif
}

}  // namespace

// A twin plant's options are the shipped config/plants/twin.yaml (its fitted parts) with the
// scenario's options laid over them key by key, so `plant: {type: twin}` is the fitted twin and
// `options: {disturbance: {enabled: false}}` turns one part off. The file's own arm file is
// resolved next to it; the resolved scenario records the merged options.
static void LayerOnShippedTwin(const JsonReader& r, const std::string& source, const PathResolver& resolve,
                        bool check_files, nlohmann::json* options) {
  const std::string shipped = ResolvePath("config/plants/twin.yaml", source, resolve);
  std::error_code ec;
  if (!fs::is_regular_file(shipped, ec)) {
    if (!check_files) return;
    r.Fail("plant.type", "the twin's fitted options config/plants/twin.yaml are not found "
                         "(looked relative to the working directory, the scenario and the "
                         "installed config/)");
  }
  nlohmann::json base = LoadYamlFileAsJson(shipped);
  for (const auto& [section, key] : kPlantFileKeys) {
    if (!base.contains(section) || !base[section].is_object() || !base[section].contains(key) ||
        !base[section][key].is_string())
      continue;
    const fs::path named = base[section][key].get<std::string>();
    if (named.is_relative())
      base[section][key] = fs::absolute(fs::path(shipped).parent_path() / named).lexically_normal().string();
  }
  base.merge_patch(*options);
  *options = std::move(base);
}

namespace {

// The resolved paths and the components' options go into meta.json and the scenario hash,
// which are JSON: a byte that is not UTF-8 there (a directory named in Latin-1) is refused here,
// at its key, not by the JSON writer with neither file nor key.
void CheckUtf8Paths(const JsonReader& r, const Scenario& s) {
  auto check = [&](const std::string& text, const std::string& key) {
    const std::size_t bad = InvalidUtf8At(text);
    if (bad == std::string::npos) return;
    r.Fail(key, fmt::format("'{}?...' is not UTF-8 (byte {}, 0x{:02X}); softmpc records paths "
                            "and options in JSON (meta.json), which must be UTF-8: rename it",
                            text.substr(0, bad), bad + 1, static_cast<unsigned char>(text[bad])));
  };
  std::function<void(const json&, const std::string&)> walk = [&](const json& j,
                                                                   const std::string& key) {
    if (j.is_string()) {
      check(j.get_ref<const std::string&>(), key);
    } else if (j.is_object()) {
      for (const auto& [k, v] : j.items()) {
        check(k, key);
        walk(v, JsonReader::Join(key, k));
      }
    } else if (j.is_array()) {
      for (std::size_t i = 0; i < j.size(); ++i) walk(j[i], JsonReader::Index(key, i));
    }
  };
  check(s.arm_file, "arm");
  check(s.initial_log, "initial.from_log");
  check(s.reference.file, "reference.file");
  walk(s.plant.options, "plant.options");
  walk(s.controller.options, "controller.options");
  walk(s.estimator.options, "estimator.options");
}

}  // namespace

Scenario ParseScenario(const json& doc, const std::string& source, const PathResolver& resolve,
                       bool check_files) {
  const JsonReader r(source);
  r.CheckKeys(doc, "", kScenarioKeys);
  Scenario s;
  s.source = source;
  s.name = r.Has(doc, "name") ? r.String(doc.at("name"), "name") : fs::path(source).stem().string();
  CheckName(r, s.name, "name");

  const std::string arm = r.String(r.Require(doc, "", "arm"), "arm");
  s.arm_file = ResolvePath(arm, source, resolve);
  std::error_code ec;
  if (check_files && !fs::is_regular_file(s.arm_file, ec))
    r.Fail("arm", NotFound("arm file", arm, source));

  const json& plant = r.Require(doc, "", "plant");
  s.plant = ParseComponent(r, plant, "plant", {"step_s"});
  s.plant_step_s = r.Positive(r.Require(plant, "plant", "step_s"), "plant.step_s");
  if (s.plant.type == "twin") LayerOnShippedTwin(r, source, resolve, check_files, &s.plant.options);
  // The plant's own arm file (model mismatch) is found like `arm`.
  if (s.plant.options.contains("mismatch") && s.plant.options["mismatch"].is_object()) {
    json& m = s.plant.options["mismatch"];
    if (m.contains("arm_file") && m["arm_file"].is_string() &&
        !m["arm_file"].get<std::string>().empty()) {
      const std::string given = m["arm_file"].get<std::string>();
      m["arm_file"] = ResolvePath(given, source, resolve);
      if (check_files && !fs::is_regular_file(m["arm_file"].get<std::string>(), ec))
        r.Fail("plant.options.mismatch.arm_file", NotFound("arm file", given, source));
    }
  }

  if (r.Has(doc, "estimator"))
    s.estimator = ParseComponent(r, doc.at("estimator"), "estimator", {});

  const json& controller = r.Require(doc, "", "controller");
  s.controller = ParseComponent(r, controller, "controller", {"rate_hz"});
  s.control_rate_hz =
      r.Positive(r.Require(controller, "controller", "rate_hz"), "controller.rate_hz");
  if (s.plant_step_s > s.control_period_s() * (1 + 1e-12)) {
    r.Fail("plant.step_s", fmt::format("{} s is longer than the control period {} s",
                                       s.plant_step_s, s.control_period_s()));
  }

  s.reference =
      ParseReference(r, r.Require(doc, "", "reference"), "reference", source, resolve, check_files);

  if (r.Has(doc, "obstacles")) {
    const json& obs = doc.at("obstacles");
    if (!obs.is_array()) r.Fail("obstacles", "expected a list of {shape, centre_m, ...}");
    for (std::size_t i = 0; i < obs.size(); ++i) s.obstacles.push_back(ParseObstacle(r, obs[i], r.Index("obstacles", i)));
  }

  if (r.Has(doc, "settle_s")) s.settle_s = r.NonNegative(doc.at("settle_s"), "settle_s");
  if (r.Has(doc, "duration_s")) {
    s.duration_s = r.Positive(doc.at("duration_s"), "duration_s");
  } else {
    s.duration_s = Reference(s.reference).EndTime() + s.settle_s;
    if (!(s.duration_s > 0)) r.Fail("duration_s", "missing (the reference has no end time)");
  }
  // Hard bounds on the counts (work limits below them are in config/limits.yaml).
  if (s.duration_s * s.control_rate_hz > kMaxControlSteps) {
    r.Fail("duration_s", fmt::format("{} s at {} Hz is {:.3g} control steps, more than the {:.0e} "
                                     "any run may have",
                                     s.duration_s, s.control_rate_hz,
                                     s.duration_s * s.control_rate_hz, kMaxControlSteps));
  }
  if (s.duration_s / s.plant_step_s > kMaxPlantSteps) {
    r.Fail(
        "plant.step_s",
        fmt::format("{} s over {} s is {:.3g} plant steps, more than the {:.0e} any run may "
                    "have",
                    s.plant_step_s, s.duration_s, s.duration_s / s.plant_step_s, kMaxPlantSteps));
  }
  if (s.duration_s < s.control_period_s()) {
    r.Fail("duration_s", fmt::format("{} s is shorter than one control period", s.duration_s));
  }
  if (r.Has(doc, "seed")) {
    const std::int64_t seed = r.Integer(doc.at("seed"), "seed");
    if (seed < 0) r.Fail("seed", "must be >= 0");
    s.seed = static_cast<std::uint64_t>(seed);
  }
  if (r.Has(doc, "delay")) {
    const json& d = doc.at("delay");
    r.CheckKeys(d, "delay", {"model", "fixed_s"});
    const std::string m =
        r.Choice(r.Require(d, "delay", "model"), "delay.model", {"none", "fixed", "measured"});
    s.delay.model = m == "none"    ? DelayModel::kNone
                    : m == "fixed" ? DelayModel::kFixed
                                   : DelayModel::kMeasured;
    if (s.delay.model == DelayModel::kFixed) {
      s.delay.fixed_s = r.NonNegative(r.Require(d, "delay", "fixed_s"), "delay.fixed_s");
    } else if (r.Has(d, "fixed_s")) {
      r.Fail("delay.fixed_s", "only allowed with model: fixed");
    }
  }
  if (r.Has(doc, "initial")) {
    const json& init = doc.at("initial");
    if (init.is_object()) {
      ParseInitialFromLog(r, init, source, resolve, check_files, &s);
    } else {
      const std::string i = r.Choice(init, "initial", {"at_reference", "straight"});
      s.initial = i == "straight" ? InitialState::kStraight : InitialState::kAtReference;
    }
  }
  if (r.Has(doc, "metrics")) {
    const json& m = doc.at("metrics");
    r.CheckKeys(m, "metrics", {"skip_s", "max_lag_s"});
    if (r.Has(m, "skip_s")) s.metrics_skip_s = r.NonNegative(m.at("skip_s"), "metrics.skip_s");
    if (r.Has(m, "max_lag_s"))
      s.metrics_max_lag_s = r.NonNegative(m.at("max_lag_s"), "metrics.max_lag_s");
  }
  if (r.Has(doc, "faults")) s.faults = ParseFaults(r, doc.at("faults"));
  if (r.Has(doc, "monitor")) {
    const json& m = doc.at("monitor");
    r.CheckKeys(m, "monitor", {"outlier_gate_m", "outlier_filter_s", "pressure_floor_pa",
                               "pressure_lag_margin", "pressure_filter_s"});
    auto read = [&](const char* key, double hi, bool positive, double* out) {
      if (!r.Has(m, key)) return;
      const std::string path = std::string("monitor.") + key;
      *out = positive ? r.Positive(m.at(key), path) : r.NonNegative(m.at(key), path);
      if (*out > hi) r.Fail(path, fmt::format("expected at most {:g}, got {:g}", hi, *out));
    };
    read("outlier_gate_m", 1.0, true, &s.monitor.outlier_gate_m);
    read("outlier_filter_s", 100.0, true, &s.monitor.outlier_filter_s);
    read("pressure_floor_pa", 1e6, true, &s.monitor.pressure_floor_pa);
    read("pressure_lag_margin", 100.0, false, &s.monitor.pressure_lag_margin);
    read("pressure_filter_s", 100.0, true, &s.monitor.pressure_filter_s);
  }
  if (r.Has(doc, "sweep")) {
    const json& w = doc.at("sweep");
    r.CheckKeys(w, "sweep", {"name", "value"});
    s.sweep_name = r.String(r.Require(w, "sweep", "name"), "sweep.name");
    CheckName(r, s.sweep_name, "sweep.name");
    s.sweep_value = r.Number(r.Require(w, "sweep", "value"), "sweep.value");
  }
  CheckPhysicalBounds(r, s);
  CheckUtf8Paths(r, s);
  if (s.metrics_skip_s >= s.duration_s) {
    r.Fail("metrics.skip_s",
           fmt::format("{} s leaves no samples in a {} s run", s.metrics_skip_s, s.duration_s));
  }
  return s;
}

Scenario LoadScenario(const std::string& file, const PathResolver& resolve) {
  return ParseScenario(LoadYamlFileAsJson(file), file, resolve);
}

json ScenarioToJson(const Scenario& s) {
  json plant = ComponentToJson(s.plant);
  plant["step_s"] = s.plant_step_s;
  json controller = ComponentToJson(s.controller);
  controller["rate_hz"] = s.control_rate_hz;
  json obstacles = json::array();
  for (const auto& o : s.obstacles) {
    json j{{"shape", ObstacleShapeName(o.shape)}, {"centre_m", Vec(o.center)}};
    if (o.shape != Obstacle::Shape::kBox) j["radius_m"] = o.radius_m;
    if (o.shape == Obstacle::Shape::kBox) j["half_extents_m"] = Vec(o.half_extents_m);
    if (o.shape == Obstacle::Shape::kCylinder || o.shape == Obstacle::Shape::kPlateWithHole)
      j["half_height_m"] = o.half_height_m;
    if (o.shape == Obstacle::Shape::kPlateWithHole) j["hole_radius_m"] = o.hole_radius_m;
    obstacles.push_back(j);
  }
  json delay{{"model", DelayModelName(s.delay.model)}};
  if (s.delay.model == DelayModel::kFixed) delay["fixed_s"] = s.delay.fixed_s;
  json sweep;
  if (!s.sweep_name.empty()) sweep = {{"name", s.sweep_name}, {"value", s.sweep_value}};
  json j{{"name", s.name},
         {"arm", s.arm_file},
         {"plant", plant},
         {"estimator", ComponentToJson(s.estimator)},
         {"controller", controller},
         {"reference", ReferenceToJson(s.reference)},
         {"obstacles", obstacles},
         {"duration_s", s.duration_s},
         {"settle_s", s.settle_s},
         {"seed", s.seed},
         {"delay", delay},
         {"initial", s.initial == InitialState::kFromLog    ? json{{"from_log", s.initial_log}}
                     : s.initial == InitialState::kStraight ? json("straight")
                                                            : json("at_reference")},
         {"metrics", {{"skip_s", s.metrics_skip_s}, {"max_lag_s", s.metrics_max_lag_s}}}};
  if (!s.faults.empty()) j["faults"] = FaultsToJson(s.faults);  // absent: the old documents
  const LoopMonitorOptions& m = s.monitor;
  if (m != LoopMonitorOptions()) {  // absent: the defaults (old documents)
    j["monitor"] = {{"outlier_gate_m", m.outlier_gate_m},
                    {"outlier_filter_s", m.outlier_filter_s},
                    {"pressure_floor_pa", m.pressure_floor_pa},
                    {"pressure_lag_margin", m.pressure_lag_margin},
                    {"pressure_filter_s", m.pressure_filter_s}};
  }
  if (!sweep.is_null()) j["sweep"] = sweep;  // absent: not swept (old documents too)
  return j;
}

namespace {

// Every string in `j` that names an existing file by an absolute path (the resolved files of a
// scenario: arm, plant.options.mismatch.arm_file, reference.file, initial.from_log, and any
// other file-valued key of the components' options), replaced by "content:<hash>" when
// `replace`; `files` collects their paths.
void FilesIn(json* j, bool replace, std::set<std::string>* files, FileDigests* digests) {
  if (j->is_object() || j->is_array()) {
    for (auto& v : *j) FilesIn(&v, replace, files, digests);
    return;
  }
  if (!j->is_string()) return;
  const std::string s = j->get<std::string>();
  std::error_code ec;
  if (s.empty() || s.size() > 4096 || !fs::path(s).is_absolute() || !fs::is_regular_file(s, ec))
    return;
  files->insert(s);
  if (replace) *j = digests->Of(s);
}

}  // namespace

const std::string& FileDigests::Of(const std::string& file) {
  auto it = digests_.find(file);
  if (it == digests_.end())
    it = digests_.emplace(file, fmt::format("content:{:016x}", Fnv1a(ReadFile(file)))).first;
  return it->second;
}

std::vector<std::string> ScenarioFiles(const Scenario& scenario) {
  json j = ScenarioToJson(scenario);
  std::set<std::string> files;
  std::error_code ec;
  for (const std::string& f : {scenario.source, scenario.arm_file, scenario.reference.file,
                               scenario.initial_log})
    if (!f.empty() && fs::is_regular_file(f, ec)) files.insert(fs::absolute(f, ec).string());
  FileDigests unused;
  FilesIn(&j, false, &files, &unused);
  return {files.begin(), files.end()};
}

std::string ScenarioHash(const Scenario& scenario, FileDigests* digests) {
  FileDigests local;
  if (!digests) digests = &local;
  json j = ScenarioToJson(scenario);
  std::error_code ec;
  if (fs::is_regular_file(scenario.arm_file, ec)) j["arm"] = digests->Of(scenario.arm_file);
  const ReferenceSpec& ref = scenario.reference;
  if (ref.type == ReferenceType::kRecorded && fs::is_regular_file(ref.file, ec))
    j["reference"]["file"] = digests->Of(ref.file);
  if (scenario.initial == InitialState::kFromLog && fs::is_regular_file(scenario.initial_log, ec))
    j["initial"]["from_log"] = digests->Of(scenario.initial_log);
  // Every other file the run reads (e.g. the twin's or a mismatched plant's own arm file).
  std::set<std::string> files;
  FilesIn(&j, true, &files, digests);
  return fmt::format("{:016x}", Fnv1a(j.dump()));
}

}  // namespace softmpc
