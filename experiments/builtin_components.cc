#include <fmt/core.h>

#include <cmath>
#include <set>

#include "common/json_reader.h"
#include "experiments/components.h"
#include "experiments/reference.h"
#include "model/arm_model.h"

#if defined(SOFTMPC_HAVE_PLANTS) && defined(SOFTMPC_HAVE_CONTROLLERS)
#define SOFTMPC_REAL_COMPONENTS 1
#include "controllers/factory.h"
#include "controllers/ik.h"
#include "controllers/mpc_controller.h"
#include "model/actuation.h"
#include "model/arm_data.h"
#include "model/kinematics.h"
#include "model/statics.h"
#include "plants/actuator.h"
#include "plants/estimator.h"
#include "plants/mismatch.h"
#include "plants/options.h"
#include "plants/plant_factory.h"
#endif

namespace softmpc {

#ifndef SOFTMPC_REAL_COMPONENTS

std::vector<std::string> AvailablePlantTypes() { return {}; }
std::vector<std::string> AvailableControllerTypes() { return {}; }

std::unique_ptr<Plant> MakePlantFromSpec(const ComponentSpec& plant,
                                         const std::vector<ObstacleSpec>&, std::uint64_t,
                                         const ArmModel&, const std::string& source) {
  throw ConfigError(source, "plant.type",
                    fmt::format("plant type '{}' is not available in this build", plant.type));
}

std::unique_ptr<Estimator> MakeEstimatorFromSpec(const ComponentSpec& estimator, bool,
                                                 const ArmModel&, const std::string& source) {
  throw ConfigError(source, "estimator.type",
                    fmt::format("estimator type '{}' is not available in this build",
                                estimator.type));
}

ComponentFactory DefaultComponentFactory() {
  return [](const Scenario& s) -> RunComponents {
    throw ConfigError(s.source, "plant.type",
                      fmt::format("plant type '{}' is not available in this build", s.plant.type));
  };
}

#else

std::vector<std::string> AvailablePlantTypes() { return {"cvode", "bullet", "twin"}; }
std::vector<std::string> AvailableControllerTypes() { return ControllerTypes(); }

namespace {

// Runs a component reader given the source "FILE (SECTION)" (its errors name keys inside the
// section) and rethrows its errors at the scenario file and the full key path, as the user
// wrote it (controller.options.solver.type).
template <typename Make>
auto AtFullKeys(const std::string& file, const std::string& section, Make make) {
  const std::string source = file + " (" + section + ")";
  try {
    return make(source);
  } catch (const ConfigError& e) {
    if (e.file() != source) throw;
    const bool whole = e.key().empty() || e.key() == "<options>";
    throw ConfigError(file, whole ? section : JoinKey(section, e.key()), e.why());
  }
}

class StateEstimatorAdapter final : public Estimator {
 public:
  StateEstimatorAdapter(const ArmModel& model, const EstimatorOptions& options)
      : est_(model, options) {}
  void Reset(const Measurement& first) override {
    est_.Reset();
    Update(first);
  }
  const Observation& Update(const Measurement& m) override {
    const bool accepted = est_.Update(m);
    obs_.time_s = m.time_s;
    obs_.q = est_.q();
    obs_.dq = est_.dq();
    obs_.chamber_pressures = m.chamber_pressures;
    obs_.tip = accepted ? MeasuredTip(m) : Eigen::Vector3d(Eigen::Vector3d::Constant(NAN));
    return obs_;
  }
  std::string name() const override { return "state_estimator"; }

 private:
  StateEstimator est_;
  Observation obs_;
};

// Options forwarded to a factory, with keys the scenario owns filled in. A key the scenario
// owns that the options also set to a different value is an error (one source of truth).
nlohmann::json WithOwned(const Scenario& s, nlohmann::json options, const std::string& path,
                         const std::string& key, const nlohmann::json& value) {
  if (options.contains(key) && options[key] != value) {
    throw ConfigError(s.source, path + "." + key,
                      fmt::format("conflicts with the scenario ({} here, {} from the scenario)",
                                  options[key].dump(), value.dump()));
  }
  options[key] = value;
  return options;
}

// options[key] as a mapping (empty if absent); anything else is a ConfigError at path.key.
nlohmann::json Section(const std::string& source, const nlohmann::json& options,
                       const std::string& path, const std::string& key) {
  if (!options.contains(key) || options[key].is_null()) return nlohmann::json::object();
  if (!options[key].is_object()) {
    throw ConfigError(source, path + "." + key,
                      fmt::format("expected a mapping, got {}", options[key].dump()));
  }
  return options[key];
}

std::unique_ptr<Plant> MakeScenarioPlant(const Scenario& s, const ArmModel& arm) {
  return MakePlantFromSpec(s.plant, s.obstacles, s.seed, arm, s.source);
}

// The radius of the spheres that stand for a non-sphere obstacle in obstacle_mpc's penalty and
// detour (model/obstacle.h SphereCover: within 2 cm of the solid).
constexpr double kCoverSphere_m = 0.01;

// The scenario's obstacles as spheres, as the controllers' options spell them: centres_m
// [[x, y, z], ...] and radii_m [r, ...]. A sphere is itself; other solids give their cover.
std::pair<nlohmann::json, nlohmann::json> ScenarioSpheres(const Scenario& s) {
  nlohmann::json centers = nlohmann::json::array(), radii = nlohmann::json::array();
  for (const auto& solid : s.obstacles) {
    for (const auto& ob : SphereCover(solid, kCoverSphere_m)) {
      centers.push_back({ob.center.x(), ob.center.y(), ob.center.z()});
      radii.push_back(ob.radius_m);
    }
  }
  return {centers, radii};
}

bool HasNonSpheres(const Scenario& s) {
  for (const auto& o : s.obstacles)
    if (o.shape != Obstacle::Shape::kSphere) return true;
  return false;
}

// initial: from_log: the log's first row, refused unless it has the arm's q and chamber sizes.
void CheckInitialLog(const Scenario& s, const ArmModel& arm) {
  if (s.initial_q_rad.size() == 0)
    throw ConfigError(
        s.source, "initial.from_log",
        fmt::format("{}: the log was not read (not found when the scenario was)", s.initial_log));
  if (s.initial_q_rad.size() != arm.nq())
    throw ConfigError(s.source, "initial.from_log",
                      fmt::format("{}: the log's q has {} entries, the arm ({}) has nq = {}",
                                  s.initial_log, s.initial_q_rad.size(), s.arm_file, arm.nq()));
  if (s.initial_p_pa.size() != arm.num_chambers())
    throw ConfigError(
        s.source, "initial.from_log",
        fmt::format("{}: the log has {} chamber pressures, the arm ({}) {} chambers", s.initial_log,
                    s.initial_p_pa.size(), s.arm_file, arm.num_chambers()));
}

// The run's first curvature (model coordinates): q = 0 (initial: straight), the damped
// least-squares IK of r(0) from q = 0 (initial: at_reference) or the log's first q (from_log).
Eigen::VectorXd InitialCurvature(const Scenario& s, const ArmModel& arm) {
  if (s.initial == InitialState::kFromLog) {
    CheckInitialLog(s, arm);
    return s.initial_q_rad;
  }
  Eigen::VectorXd q = Eigen::VectorXd::Zero(arm.nq());
  if (s.initial == InitialState::kAtReference) {
    ArmData data = arm.MakeData();
    IkOptions ik;
    ik.max_iterations = 200;
    SolveIk(arm, data, Reference(s.reference).At(0), ik, q);
  }
  return q;
}

}  // namespace

std::unique_ptr<Controller> MakeScenarioController(const Scenario& s, const ArmModel& arm) {
  const std::vector<std::string> types = ControllerTypes();
  if (std::find(types.begin(), types.end(), s.controller.type) == types.end()) {
    std::string list;
    for (const auto& t : types) list += (list.empty() ? "" : ", ") + t;
    throw ConfigError(
        s.source, "controller.type",
        fmt::format("unknown controller type '{}' (expected one of: {})", s.controller.type, list));
  }
  nlohmann::json o =
      WithOwned(s, s.controller.options, "controller.options", "period_s", s.control_period_s());
  // obstacle_mpc's penalty and osc's potential field (the lab: one field per object) push from
  // the scenario's spheres unless the options name their own.
  if (s.controller.type == "obstacle_mpc" || (s.controller.type == "osc" && !s.obstacles.empty())) {
    nlohmann::json obstacles = Section(s.source, o, "controller.options", "obstacles");
    if (!obstacles.contains("centres_m") && !obstacles.contains("centers")) {
      const auto [centers, radii] = ScenarioSpheres(s);
      obstacles["centres_m"] = centers;
      if (!obstacles.contains("radius_m")) obstacles["radii_m"] = radii;  // the detour's spheres
    }
    o["obstacles"] = obstacles;
  }
  if (s.controller.type == "soft_mpc") {
    // The offline joint set is built from the scenario's spheres, and must reach most of the
    // reference path (72 samples of it).
    // Non-sphere obstacles reach the finder as solids, after construction (set_obstacle_solids).
    nlohmann::json obstacles = Section(s.source, o, "controller.options", "obstacles");
    if (!obstacles.contains("centres_m") && !obstacles.contains("centers") && !HasNonSpheres(s)) {
      const auto [centers, radii] = ScenarioSpheres(s);
      obstacles["centres_m"] = centers;
      obstacles["radii_m"] = radii;
    }
    o["obstacles"] = obstacles;
    nlohmann::json joint_set = Section(s.source, o, "controller.options", "joint_set");
    // The set must contain the configuration the run starts in (else its first seconds are spent
    // getting into the box, wherever that takes the tip).
    if (!joint_set.contains("start_q_rad")) {
      const Eigen::VectorXd q0 = InitialCurvature(s, arm);
      joint_set["start_q_rad"] = std::vector<double>(q0.data(), q0.data() + q0.size());
    }
    if (!joint_set.contains("targets")) {
      const Reference reference(s.reference);
      nlohmann::json targets = nlohmann::json::array();
      constexpr int kTargets = 72;
      for (int k = 0; k < kTargets; ++k) {
        const Eigen::Vector3d r = reference.At(reference.EndTime() * k / kTargets);
        targets.push_back({r.x(), r.y(), r.z()});
      }
      joint_set["targets"] = targets;
    }
    o["joint_set"] = joint_set;
  }
  std::unique_ptr<Controller> controller =
      AtFullKeys(s.source, "controller.options", [&](const std::string& source) {
        return MakeController(s.controller.type, arm, JsonToYaml(o), source);
      });
  if (s.controller.type == "soft_mpc" && HasNonSpheres(s)) {
    const nlohmann::json& given = o["obstacles"];
    if (given.contains("centres_m") || given.contains("centers"))
      throw ConfigError(s.source, "controller.options.obstacles.centres_m",
                        "soft_mpc takes a scenario's non-sphere obstacles as solids; do not give "
                        "centres_m beside them");
    auto* mpc = dynamic_cast<MpcController*>(controller.get());
    if (mpc == nullptr)
      throw ConfigError(s.source, "controller.type", "soft_mpc is not an MPC controller here");
    try {
      mpc->set_obstacle_solids(s.obstacles);
    } catch (const std::invalid_argument& e) {
      throw ConfigError(s.source, "obstacles", e.what());
    }
  }
  return controller;
}

namespace {

std::unique_ptr<Estimator> MakeScenarioEstimator(const Scenario& s, const ArmModel& arm) {
  return MakeEstimatorFromSpec(s.estimator, s.plant.type == "cvode" || s.plant.type == "twin", arm,
                               s.source);
}

// The model's curvature q in the plant's coordinates. The plant's own arm file
// (plant.options.mismatch.arm_file) may split the segments into other sections than the
// controllers' model (e.g. an underactuated plant of 2 sections per segment): each segment's
// total bending is then spread equally over the plant's sections.
Eigen::VectorXd PlantCurvature(const Scenario& s, const ArmModel& model, const Eigen::VectorXd& q) {
  const nlohmann::json& o = s.plant.options;
  if (!o.contains("mismatch") || !o["mismatch"].is_object() ||
      !o["mismatch"].contains("arm_file"))
    return q;
  const ArmParams plant = PlantArmParams(
      model.params(), AtFullKeys(s.source, "plant.options", [&](const std::string& source) {
        return MismatchOptionsFromYaml(JsonToYaml(o["mismatch"]), source);
      }));
  const auto& from = model.params().segments;
  if (plant.segments.size() != from.size()) {
    throw ConfigError(s.source, "plant.options.mismatch.arm_file",
                      fmt::format("the plant's arm has {} segments, the controllers' model {}",
                                  plant.segments.size(), from.size()));
  }
  bool same = true;
  for (std::size_t seg = 0; seg < from.size(); ++seg)
    same = same && plant.segments[seg].sections == from[seg].sections;
  if (same) return q;
  Eigen::VectorXd out(2 * [&] {
    int n = 0;
    for (const auto& seg : plant.segments) n += seg.sections;
    return n;
  }());
  int in = 0, at = 0;
  for (std::size_t seg = 0; seg < from.size(); ++seg) {
    Eigen::Vector2d total = Eigen::Vector2d::Zero();
    for (int i = 0; i < from[seg].sections; ++i, ++in) total += q.segment<2>(2 * in);
    const int n = plant.segments[seg].sections;
    for (int i = 0; i < n; ++i, ++at) out.segment<2>(2 * at) = total / n;
  }
  return out;
}

}  // namespace

std::unique_ptr<Plant> MakePlantFromSpec(const ComponentSpec& plant,
                                         const std::vector<ObstacleSpec>& obstacles,
                                         std::uint64_t seed, const ArmModel& arm,
                                         const std::string& source) {
  nlohmann::json o = plant.options;
  // Sections present as (possibly empty) mappings: the plants' reader mishandles absent ones.
  for (const char* section : {"mismatch", "valves", "sensor"})
    o[section] = Section(source, o, "plant.options", section);
  // The run seed drives the sensor noise.
  return AtFullKeys(source, "plant.options", [&](const std::string& options_source) {
    return MakePlant(plant.type, arm, JsonToYaml(o), obstacles, seed, source, options_source);
  });
}

std::unique_ptr<Estimator> MakeEstimatorFromSpec(const ComponentSpec& estimator,
                                                 bool plant_has_truth, const ArmModel& arm,
                                                 const std::string& source) {
  if (estimator.type == "truth") {
    if (!plant_has_truth) {
      throw ConfigError(source, "estimator.type",
                        "truth needs a plant with ground-truth q (cvode)");
    }
    return std::make_unique<TruthEstimator>();
  }
  if (estimator.type != "default") {
    throw ConfigError(
        source, "estimator.type",
        fmt::format("unknown estimator type '{}' (expected default or truth)", estimator.type));
  }
  const EstimatorOptions opts =
      AtFullKeys(source, "estimator.options", [&](const std::string& options_source) {
        return EstimatorOptionsFromYaml(JsonToYaml(estimator.options), options_source);
      });
  return std::make_unique<StateEstimatorAdapter>(arm, opts);
}

ComponentFactory DefaultComponentFactory() {
  return [](const Scenario& s) -> RunComponents {
    const ArmModel arm = ArmModel::FromYaml(s.arm_file);
    RunComponents c;
    c.plant = MakeScenarioPlant(s, arm);
    c.controller = MakeScenarioController(s, arm);
    c.estimator = MakeScenarioEstimator(s, arm);
    c.p_max_pa = arm.p_max();

    const Eigen::VectorXd q = InitialCurvature(s, arm);
    Eigen::VectorXd p = Eigen::VectorXd::Zero(arm.num_chambers());
    if (s.initial == InitialState::kAtReference) {
      ArmData data = arm.MakeData();
      Eigen::VectorXd u = Eigen::VectorXd::Zero(arm.nu());
      StaticPseudoPressure(arm, data, q, u);
      PseudoToChamber(arm, u, p);
    } else if (s.initial == InitialState::kFromLog) {
      p = s.initial_p_pa;  // at rest (q̇ = 0) with the log's first pressures, held until the
                           // first command
    }
    c.initial = c.plant->RestState(PlantCurvature(s, arm, q), p);
    c.initial_command = p;
    // The loop's checks know what the controller knows: the scenario's arm and its valves.
    c.monitor =
        std::make_unique<LoopMonitor>(arm, ActuatorOptions::FromArm(arm.params()), s.monitor);
    c.versions = {{"arm", arm.params().name},
                  {"plant", c.plant->name()},
                  {"controller", c.controller->name()}};
    return c;
  };
}

#endif

}  // namespace softmpc
