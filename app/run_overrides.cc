#include "app/run_overrides.h"

#include <fmt/core.h>

#include <algorithm>
#include <filesystem>

#include "app/command_registry.h"
#include "common/json_reader.h"
#include "experiments/components.h"

namespace softmpc::app {

void AddRunOverrideOptions(CLI::App* cmd, RunOverrideArgs* args, bool with_set_and_plant) {
  if (with_set_and_plant) {
    cmd->add_option("--set", args->set,
                    "Set a scenario key for this run, KEY=VALUE (dotted key, YAML value), e.g. "
                    "controller.options.horizon=15 or reference.centre_m=[0,0,-0.25]; repeatable, "
                    "applied in order after --plant; unknown keys are refused")
        ->allow_extra_args(false);
    cmd->add_option("--plant", args->plant,
                    "Replace the plant (of the scenario, or the suite's plants) with this type "
                    "(cvode, bullet, twin) and its shipped options config/plants/<type>.yaml; the "
                    "scenario's step_s is kept");
  }
  args->duration = cmd->add_option("--duration", args->duration_s,
                                   "Run length in seconds (default: the scenario's duration_s); "
                                   "the last --duration given counts")
                       ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast)
                       ->default_str("");
}

std::vector<ScenarioOverride> MakeRunOverrides(const RunOverrideArgs& args) {
  std::vector<ScenarioOverride> out;
  if (!args.plant.empty()) {
    const std::string option = "--plant " + args.plant;
    const std::vector<std::string> types = AvailablePlantTypes();
    if (std::find(types.begin(), types.end(), args.plant) == types.end()) {
      std::string list;
      for (const auto& t : types) list += (list.empty() ? "" : ", ") + t;
      throw ConfigError(option, "", fmt::format("unknown plant type (plant types: {})", list));
    }
    const std::string file = ResolveResource("config/plants/" + args.plant + ".yaml");
    std::error_code ec;
    if (!std::filesystem::is_regular_file(file, ec))
      throw ConfigError(option, "",
                        fmt::format("the shipped options config/plants/{}.yaml are not found "
                                    "(from the working directory or softmpc's installed files)",
                                    args.plant));
    nlohmann::json options = LoadYamlFileAsJson(file);
    if (options.is_null()) options = nlohmann::json::object();
    out.push_back({"plant",
                   {{"type", args.plant}, {"name", args.plant}, {"options", options}},
                   fmt::format("{} ({})", option, file)});
  }
  for (const auto& text : args.set) out.push_back(ParseSetOverride(text, "--set"));
  if (args.duration && args.duration->count() > 0) {
    out.push_back({"duration_s", args.duration_s, fmt::format("--duration {:g}", args.duration_s)});
  }
  return out;
}

ComponentFactory WithOverrideErrors(ComponentFactory factory,
                                    std::vector<ScenarioOverride> overrides) {
  if (overrides.empty()) return factory;
  return [factory = std::move(factory), overrides = std::move(overrides)](const Scenario& s) {
    try {
      return factory(s);
    } catch (const ConfigError& e) {
      throw ErrorForOverrides(e, overrides);
    }
  };
}

std::vector<RunSpec> ExpandSuiteFile(const std::string& suite_file,
                                     const std::vector<ScenarioOverride>& overrides,
                                     std::string* suite_name, bool quiet) {
  SuiteSpec spec = LoadSuite(suite_file, ResolveResource);
  for (const auto& o : overrides) {
    if (o.path == "plant") spec.plants.clear();  // --plant: every run on that plant
  }
  spec.run_overrides = overrides;
  if (suite_name) *suite_name = spec.name;
  if (quiet) return ExpandSuite(spec, ResolveResource);
  return ExpandSuite(spec, ResolveResource, [&](std::size_t done, std::size_t total) {
    fmt::print(stderr, "softmpc: {}: {} of {} runs expanded and checked\n", suite_file, done,
               total);
  });
}

WorkflowResult RunAndReport(const std::string& name, const std::string& source,
                            const std::vector<RunSpec>& runs, const std::filesystem::path& out,
                            const WorkflowOptions& options, const ComponentFactory& factory,
                            const ReportExtra& extra) {
  WorkflowResult result;
  // The report is written into the directory the runs went to, before it becomes `out` (with
  // --force, the new output is swapped in only when complete, report included).
  result.summary = RunSuite(
      SuiteManifest(name, source, runs), runs, factory, out, options.suite,
      [&](const std::filesystem::path& dir, const SuiteRunSummary& summary) {
        if (options.report && options.suite.shard_count == 1 && summary.failed == 0) {
          result.report = WriteReport(dir, options.report_options);
          result.reported = true;
          if (extra) extra(dir, result);
        }
      });
  return result;
}

}  // namespace softmpc::app
