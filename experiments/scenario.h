// Scenarios and suites as data (config/scenarios/*.yaml, config/suites/*.yaml).
//
// Scenario schema (every key not marked optional is required; unknown keys are errors):
//
//   name: circle_mpc              # optional, default: the file's stem
//   arm: config/arms/sopra.yaml   # arm parameter file
//   plant:
//     type: cvode                 # cvode | bullet (or a type a test registers)
//     name: cvode                 # optional label in run ids and reports, default: type
//     step_s: 0.001               # integration step between control instants
//     options: {...}              # optional, forwarded to the plant factory (mismatch, noise,
//                                 # actuator dynamics, contact), validated there
//   estimator:                    # optional, default {type: default}
//     type: default               # default: the plant's StateEstimator; truth: q_true
//     options: {...}
//   controller:
//     type: robust_mpc            # forwarded to MakeController
//     name: mpc                   # optional label, default: type
//     rate_hz: 15                 # control rate (sample and hold)
//     options: {...}              # optional, forwarded to the controller factory
//   reference:
//     type: circle                # circle | square | figure8 | steps | hold | recorded
//     centre_m: [0, 0, -0.26]     # circle, square, figure8
//     radius_m: 0.10              # circle          side_m: square
//     width_m / height_m          # figure8
//     period_s: 10  turns: 2      # circle, square, figure8 (turns optional, default 1)
//     start_angle_deg: 0          # optional, circle
//     clockwise: false            # optional
//     start_s: 0                  # optional: hold the start point until then
//     points: [[x,y,z], ...]  hold_s: 3     # steps
//     point: [x, y, z]                      # hold
//     file: log.csv               # recorded (only type and these three keys, all required):
//     time_column: timestamp      #   a CSV with a header line; its times (s) and x, y, z (m,
//     columns: [x_ref, y_ref, z_ref]  # world frame) columns; linear between rows, the first
//                                 #   row held before its time (the run starts at t = 0
//                                 #   whatever the file's first time), the last after; the
//                                 #   reference's end time is the last row's time
//   obstacles:                    # optional; shape: sphere (the default) | box | cylinder |
//                                 # plate_with_hole (model/obstacle.h), world frame, m
//     - {centre_m: [x, y, z], radius_m: 0.02}                         # a sphere
//     - {shape: box, centre_m: [x, y, z], half_extents_m: [hx, hy, hz]}
//     - {shape: cylinder, centre_m: [x, y, z], radius_m: r, half_height_m: h}   # axis z
//     - {shape: plate_with_hole, centre_m: [x, y, z], radius_m: r, hole_radius_m: rh,
//        half_height_m: h}        # an annular plate about z, h half its thickness
//   duration_s: 22                # optional, default: the reference's end time + settle_s
//   settle_s: 2                   # optional, default 0
//   seed: 1                       # optional, default 0
//   delay: {model: none}          # optional: none | fixed (with fixed_s) | measured
//   initial: at_reference         # optional: at_reference (rest, statically holding r(0)) |
//                                 # straight (rest, q = 0, p = 0) |
//                                 # {from_log: F.csv}: rest at the log's first q with its first
//                                 # row's chamber pressures (measured, else commanded): a lab
//                                 # MPC_logger file or a softmpc log.csv (identification's
//                                 # ReadLog: lab θy sign and mbar converted); its q must have
//                                 # the arm's size
//   metrics: {skip_s: 0, max_lag_s: 2}      # optional: samples before skip_s are ignored
//   faults: [{type: nan_frames, start_s: 2, duration_s: 0.1}, ...]  # optional (faults.h)
//   monitor: {outlier_gate_m: 0.02, outlier_filter_s: 0.5,     # optional: the loop's checks
//             pressure_floor_pa: 1000, pressure_lag_margin: 1.0, pressure_filter_s: 0.2}
//                                 # (loop_monitor.h); these are the defaults
//   sweep: {name: rate_hz, value: 30}   # optional label, set by a suite's sweep: which swept
//                                 # quantity this run has at which value (no effect on the run)
//
// Suite schema:
//
//   name: paper_circle            # optional, default: the file's stem
//   scenarios: [config/scenarios/circle.yaml, ...]
//   controllers: [...]            # optional; each replaces the scenario's controller (same
//                                 # keys as `controller`, rate_hz defaults to the scenario's)
//   plants: [...]                 # optional; each replaces the scenario's plant (same keys as
//                                 # `plant`, step_s defaults to the scenario's); a bare string
//                                 # is {type: <string>}; `arm: FILE` in an entry replaces
//                                 # the scenario's arm file for that plant's runs, the
//                                 # controller's model included (e.g. ideal valves)
//   seeds: [1, 2, 3]              # optional, default: the scenario's seed
//   overrides: {duration_s: 5}    # optional; top-level scenario keys applied to every scenario
//   sweep:                        # optional: every run above once per value (between plants
//     name: rate_hz               # and seeds in the nesting), labelled `sweep` in the scenario
//     values: [10, 15, 30]        # the swept quantity's values (numbers: the plots' x axis)
//     set:                        # scenario keys (dotted paths) and their value per entry of
//       controller.rate_hz: [10, 15, 30]            # `values`, applied after the suite's
//       controller.options.horizon: [5, 7, 14]      # controller/plant entries; or
//       controller.options.horizon: {values: [5, 7, 14], controllers: [robust_mpc]}
//                                 # (only the runs of these controller types get the key)
//
// Paths (arm, scenarios, reference.file, initial.from_log) are tried as given, then relative to the
// file that names them, then through the resource resolver (the app's installed config/).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <map>
#include <string>
#include <vector>

#include "experiments/faults.h"
#include "experiments/reference.h"
#include "model/arm_model.h"
#include "model/obstacle.h"

namespace softmpc {

/// Resolves a resource path (e.g. "config/arms/sopra.yaml") to a readable file, or returns
/// it unchanged.
using PathResolver = std::function<std::string(const std::string&)>;

/// A plant, controller or estimator choice: type, display name, options (JSON; forwarded to
/// the factory, which validates them).
struct ComponentSpec {
  std::string type;
  std::string name;
  nlohmann::json options = nlohmann::json::object();
};

/// A scenario's obstacles are the model's solids (model/obstacle.h).
using ObstacleSpec = Obstacle;

class JsonReader;
/// One entry of a scenario's `obstacles` list at `path` (e.g. "obstacles[1]"): shape (default
/// sphere) and that shape's keys; throws ConfigError naming the key on anything else.
Obstacle ParseObstacle(const JsonReader& r, const nlohmann::json& node, const std::string& path);

enum class DelayModel { kNone, kFixed, kMeasured };
const char* DelayModelName(DelayModel model);

struct DelaySpec {
  DelayModel model = DelayModel::kNone;
  double fixed_s = 0;  ///< with kFixed
};

enum class InitialState { kAtReference, kStraight, kFromLog };

/// Hard bounds of one run (not lifted by --allow-large; the work limits of
/// config/limits.yaml are far below them).
constexpr double kMaxControlSteps = 1e9;
constexpr double kMaxPlantSteps = 1e12;

struct Scenario {
  std::string name;
  std::string source;    ///< the file it came from
  std::string arm_file;  ///< resolved path
  ComponentSpec plant;
  double plant_step_s = 0;
  ComponentSpec estimator{"default", "default", nlohmann::json::object()};
  ComponentSpec controller;
  double control_rate_hz = 0;
  ReferenceSpec reference;
  std::vector<ObstacleSpec> obstacles;
  double duration_s = 0;
  double settle_s = 0;
  std::uint64_t seed = 0;
  DelaySpec delay;
  InitialState initial = InitialState::kAtReference;
  /// initial: {from_log: F}: the log (absolute path once found), its first row's q (our
  /// convention, rad) and chamber pressures (measured if logged, else commanded; Pa). q and p
  /// are empty when the log was not read (a report reading old metadata without the file).
  std::string initial_log;
  Eigen::VectorXd initial_q_rad, initial_p_pa;
  double metrics_skip_s = 0;
  double metrics_max_lag_s = 2;
  std::vector<FaultSpec> faults;  ///< injected faults (faults.h); empty: none
  LoopMonitorOptions monitor;     ///< thresholds of the loop's checks (loop_monitor.h)
  /// A suite sweep's label (empty name: not swept): the quantity and this run's value.
  std::string sweep_name;
  double sweep_value = std::nan("");

  double control_period_s() const { return 1.0 / control_rate_hz; }
  /// K = round(duration / T), at least 1 (ParseScenario bounds it by kMaxControlSteps).
  std::int64_t control_steps() const {
    const double k = std::round(duration_s / control_period_s());
    return k < 1 ? 1 : k > 9e15 ? static_cast<std::int64_t>(9e15) : static_cast<std::int64_t>(k);
  }
};

/// Parses and validates a scenario document (`source` names it in errors). Throws ConfigError.
/// With check_files false the arm file need not exist (reports reading old metadata).
Scenario ParseScenario(const nlohmann::json& doc, const std::string& source,
                       const PathResolver& resolve, bool check_files = true);
/// Reads a scenario file. Throws ConfigError (file, key, problem).
Scenario LoadScenario(const std::string& file, const PathResolver& resolve);
/// The resolved scenario as a document ParseScenario reads back to the same scenario.
nlohmann::json ScenarioToJson(const Scenario& scenario);

/// One per-run override from the command line (`softmpc run/suite --set KEY=VALUE`, `--plant`,
/// `--duration`): a dotted scenario key, its value, and the option as the user wrote it, which
/// errors about that key name instead of the scenario file.
struct ScenarioOverride {
  std::string path;     ///< dotted scenario key, e.g. controller.options.horizon
  nlohmann::json value;
  std::string option;   ///< e.g. "--set controller.options.horizon=15"
};

/// "dotted.key=value": the value read as YAML (a scalar such as 15, 0.5 or pressure_mpc, or a
/// flow sequence or mapping such as [0, 0, -0.25] or {model: fixed, fixed_s: 0.01}). The key is
/// checked as a suite sweep's `set:` keys are (a top-level scenario key other than name-less
/// labels: not `sweep` or `seed`). Throws ConfigError naming `option` (e.g. "--set").
ScenarioOverride ParseSetOverride(const std::string& text, const std::string& option = "--set");

/// Applies the overrides in order to a scenario document, as a suite's sweep `set:` applies its
/// keys (mappings created on the way). A mapping given for `plant` or `controller` keeps the
/// document's step_s or rate_hz unless it sets them (as a suite's plant and controller entries
/// do). A path through a value that is not a mapping is a ConfigError naming the override.
void ApplyScenarioOverrides(nlohmann::json* doc, const std::vector<ScenarioOverride>& overrides);

/// If `error` is about a key one of the overrides set (the key itself, inside it, or a mapping
/// it was written into; component factories' errors "FILE (plant.options)" / key included),
/// the same error naming the override as the user wrote it and the scenario file; otherwise
/// `error` with the overrides applied listed after its reason (none: `error` itself). Used wherever a run's document is validated (ParseScenario, ExpandSuite, the
/// component factory).
ConfigError ErrorForOverrides(const ConfigError& error,
                              const std::vector<ScenarioOverride>& overrides);

/// LoadScenario with the overrides applied to the file's document before it is parsed; errors
/// about an overridden key name the override (ErrorForOverrides).
Scenario LoadScenario(const std::string& file, const PathResolver& resolve,
                      const std::vector<ScenarioOverride>& overrides);

struct SuiteSpec {
  std::string name;
  std::string source;
  std::vector<std::string> scenario_files;  ///< resolved
  std::vector<nlohmann::json> controllers;  ///< raw `controller` documents (may be empty)
  std::vector<nlohmann::json> plants;       ///< raw `plant` documents (may be empty)
  std::vector<std::uint64_t> seeds;         ///< may be empty: the scenario's own seed
  nlohmann::json overrides = nlohmann::json::object();
  /// `sweep` (empty name: none): values and, per dotted scenario path, one value per entry.
  std::string sweep_name;
  std::vector<double> sweep_values;
  struct SweepKey {
    std::string path;                    ///< dotted scenario key
    std::vector<nlohmann::json> values;  ///< one per sweep value
    /// Controller types the key applies to (empty: every run), e.g. a horizon only the MPCs have.
    std::vector<std::string> controllers;
  };
  std::vector<SweepKey> sweep_set;
  /// Command-line overrides (not part of the file): applied to every scenario and, last, to
  /// every run's document (after the controller and plant entries and the sweep's keys).
  std::vector<ScenarioOverride> run_overrides;
};

SuiteSpec LoadSuite(const std::string& file, const PathResolver& resolve);

/// One run of a suite: its position in the unsharded order, a unique id (also its directory
/// name) and the fully resolved scenario.
struct RunSpec {
  int index = 0;
  std::string id;
  Scenario scenario;
};

/// scenarios × controllers × plants × seeds, in that nesting order (seeds innermost). Every
/// combination is validated (ConfigError naming the scenario file or the suite file). Run ids
/// are `<scenario>__<controller>__<plant>__s<seed>`, with `__<sweep name><value>` before the seed
/// in a swept suite; duplicates are an error.
/// `progress`, if set, is called every 10000 runs with the runs expanded and the total (a
/// 1e5-seed suite takes seconds to expand). Cost: linear in the runs, about 5 kB each.
std::vector<RunSpec> ExpandSuite(
    const SuiteSpec& suite, const PathResolver& resolve,
    const std::function<void(std::size_t done, std::size_t total)>& progress = {});

/// The run-id part of a swept run: the sweep's name and the value (%g, no '+'), e.g. rate_hz30.
std::string SweepLabel(const std::string& name, double value);

/// A run id can be a directory name: 1–200 letters, digits, '-', '_' or '.', not starting with
/// '.' (no "..", no "/", no hidden or .tmp- names).
bool IsValidRunId(const std::string& id);

/// Hash (16 hex digits, FNV-1a 64) of the fully resolved scenario: ScenarioToJson with the
/// paths of the files it reads (arm, recorded reference, initial log) replaced by their content,
/// so the same scenario named by another path hashes the same and an edited file or scenario
/// does not.
/// Every other file-valued string of the resolved scenario (an absolute path to an existing
/// file, e.g. plant.options.mismatch.arm_file) is replaced by its content too.
/// `digests`, if given, keeps each file's digest for the next hash (a suite's runs read the same
/// arm: one read per file, not per run).
class FileDigests {
 public:
  const std::string& Of(const std::string& file);  ///< "content:<16 hex digits>"

 private:
  std::map<std::string, std::string> digests_;
};
std::string ScenarioHash(const Scenario& scenario, FileDigests* digests = nullptr);

/// The files a run of `scenario` reads (absolute): its scenario file, arm, recorded reference,
/// initial log and every other file the resolved scenario names.
std::vector<std::string> ScenarioFiles(const Scenario& scenario);

/// A single scenario as a one-run suite.
std::vector<RunSpec> SingleRun(const Scenario& scenario);

/// Deterministic shard k of n (1 ≤ k ≤ n): the runs whose index ≡ k − 1 (mod n).
std::vector<RunSpec> ShardOf(const std::vector<RunSpec>& runs, int k, int n);

}  // namespace softmpc
