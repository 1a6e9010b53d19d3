// `softmpc replay-controller`: the controller-replay check (experiments/controller_replay.h). For
// every scenario of a suite (or one scenario) whose reference is recorded from a real log, the
// scenario's controller (or each of the suite's) is fed the log's states and reference, and its
// commands are set beside the logged ones: does the replica command what the real controller did?
#include <fmt/core.h>
#include <fmt/ranges.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "app/command_registry.h"
#include "app/run_overrides.h"
#include "common/config_error.h"
#include "experiments/components.h"
#include "experiments/controller_replay.h"
#include "experiments/reference.h"
#include "experiments/scenario.h"
#include "identification/log.h"
#include "model/arm_model.h"

namespace softmpc::app {
namespace {

struct ReplayArgs {
  std::string file;
  std::vector<std::string> controllers;
  std::string out;
  ControllerReplayOptions options;
  RunOverrideArgs overrides;
};

std::string Entries(const Eigen::VectorXd& v, double scale, const char* format) {
  std::string s;
  for (int i = 0; i < v.size(); ++i) {
    if (i) s += " ";
    s += std::isfinite(v[i]) ? fmt::format(fmt::runtime(format), v[i] * scale) : "nan";
  }
  return s;
}

bool IsSuiteFile(const std::string& file) {
  const YAML::Node doc = YAML::LoadFile(file);
  return doc.IsMap() && doc["scenarios"];
}

int RunReplayCommand(const ReplayArgs& args) {
  const std::string file = ResolveResource(args.file);
  const std::vector<ScenarioOverride> overrides = MakeRunOverrides(args.overrides);
  std::vector<RunSpec> runs;
  if (IsSuiteFile(file)) {
    std::string name;
    runs = ExpandSuiteFile(file, overrides, &name);
  } else {
    runs = SingleRun(LoadScenario(file, ResolveResource, overrides));
  }
  // One replay per scenario × controller (plants and seeds do not enter: there is no plant).
  std::vector<const Scenario*> picked;
  std::set<std::pair<std::string, std::string>> seen;
  for (const RunSpec& run : runs) {
    const Scenario& s = run.scenario;
    const std::string& controller = s.controller.name.empty() ? s.controller.type : s.controller.name;
    if (!args.controllers.empty() &&
        std::find(args.controllers.begin(), args.controllers.end(), controller) ==
            args.controllers.end())
      continue;
    if (!seen.insert({s.name, controller}).second) continue;
    if (s.reference.type != ReferenceType::kRecorded)
      throw ConfigError(s.source, "reference",
                        "the controller replay needs a recorded reference (the real run's log, "
                        "whose states and commands it replays); this one is not recorded");
    picked.push_back(&s);
  }
  if (picked.empty())
    throw ConfigError(file, "controllers", "no run has a controller named " +
                                               fmt::format("{}", fmt::join(args.controllers, ", ")));
  std::ofstream csv;
  if (!args.out.empty()) {
    const std::filesystem::path out(args.out);
    if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path());
    csv.open(out);
    if (!csv) throw std::runtime_error("--out " + args.out + ": cannot write the file");
    csv << "scenario,controller,log,time_s,chamber,logged_pa,replica_pa\n";
  }
  fmt::print(
      "Controller replay: each controller fed the real run's states and reference; its commands "
      "against the logged ones (kPa), their correlation per chamber, and how alike each drives "
      "segment 2 and segment 1 (correlation of chamber j of segment 2 with chamber j of segment "
      "1), logged against replica\n\n");
  fmt::print("| scenario | controller | rows | fallbacks | RMS replica − logged | RMS logged | "
             "correlation per chamber | segments alike: logged | segments alike: replica |\n");
  fmt::print("|---|---|---:|---:|---:|---:|---|---|---|\n");
  for (const Scenario* s : picked) {
    const ArmModel arm = ArmModel::FromYaml(s->arm_file);
    const std::unique_ptr<Controller> controller = MakeScenarioController(*s, arm);
    const TimeSeriesLog log = ReadLog(s->reference.file);
    const Reference reference(s->reference);
    const std::string name = s->controller.name.empty() ? s->controller.type : s->controller.name;
    fmt::print(stderr, "replay-controller: {} with {} on {} ({} rows)\n", s->name, name,
               std::filesystem::path(log.source).filename().string(), log.time.size());
    const ControllerReplayResult r = ReplayController(log, *controller, reference, args.options);
    fmt::print("| {} | {} | {} | {} | {:.1f} | {:.1f} | {} | {} | {} |\n", s->name, name,
               r.time.size(), r.fallbacks, r.rms_difference_all_pa / 1e3, r.rms_logged_pa / 1e3,
               Entries(r.correlation, 1, "{:.2f}"), Entries(r.segment_alike_logged, 1, "{:.2f}"),
               Entries(r.segment_alike_replica, 1, "{:.2f}"));
    if (csv) {
      for (int k = 0; k < r.time.size(); ++k)
        for (int j = 0; j < r.logged.cols(); ++j)
          csv << fmt::format("{},{},{},{:.6f},{},{:.3f},{:.3f}\n", s->name, name,
                             std::filesystem::path(log.source).filename().string(), r.time[k], j,
                             r.logged(k, j), r.replica(k, j));
    }
  }
  if (csv) fmt::print("\nwrote {}\n", args.out);
  return 0;
}

const CommandRegistrar kReplayController("replay-controller", [](CLI::App& parent) {
  auto args = std::make_shared<ReplayArgs>();
  CLI::App* sub = parent.add_subcommand(
      "replay-controller",
      "Feed a controller the states and reference of a real closed-loop log (a scenario's "
      "recorded reference) and compare its commands with the logged ones");
  sub->add_option("file", args->file,
                  "Suite or scenario YAML whose references are recorded from real logs "
                  "(e.g. config/suites/paper_sim_to_real.yaml)")
      ->required();
  sub->add_option("--controller", args->controllers,
                  "Only the suite's controllers of these names (default: every one)");
  sub->add_option("--smoothing-window", args->options.smoothing.half_window_s,
                  "Half window of the smoothing that gives the logged states' rates (s)")
      ->capture_default_str();
  sub->add_option("--out", args->out,
                  "CSV to write (one row per scenario, controller, log row and chamber)");
  AddRunOverrideOptions(sub, &args->overrides);
  return CommandHandle{sub, [args] { return RunReplayCommand(*args); }};
});

}  // namespace
}  // namespace softmpc::app
