// `softmpc serve SCENARIO --out DIR (--endpoints-file F | --measurements E --commands E)`: the
// scenario's controller as a real-time loop against a plant server (docs/realtime.md), logged
// and reported as `softmpc run` logs and reports a run.
#include <fmt/core.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <thread>

#include "app/command_registry.h"
#include "app/realtime_options.h"
#include "app/run_overrides.h"
#include "app/work_limits_option.h"
#include "common/json_reader.h"
#include "experiments/components.h"
#include "experiments/output.h"
#include "realtime/served_controller.h"
#include "reports/workflow.h"

namespace softmpc::app {
namespace {

struct ServeArgs {
  std::string scenario, out, config = "config/realtime/serve.yaml", endpoints_file;
  realtime::ServeOptions serve;
  bool force = false, quiet = false, no_plots = false;
  RunOverrideArgs overrides;
};

// The plant server's endpoints file, waited for up to `timeout_s` (it is written once bound).
void ReadEndpoints(const std::string& file, double timeout_s, realtime::ServeOptions* o) {
  namespace fs = std::filesystem;
  const auto give_up = std::chrono::steady_clock::now() +
                       std::chrono::duration<double>(timeout_s);
  std::error_code ec;
  while (!fs::exists(file, ec)) {
    if (realtime::StopRequested().load() || std::chrono::steady_clock::now() > give_up)
      throw std::runtime_error(fmt::format(
          "serve: the endpoints file {} did not appear within {} s (start softmpc plant-server "
          "with --endpoints-file {})", file, timeout_s, file));
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const nlohmann::json j = nlohmann::json::parse(ReadFile(file), nullptr, false);
  if (!j.is_object() || !j.contains("measurements") || !j.contains("commands") ||
      !j["measurements"].is_string() || !j["commands"].is_string())
    throw std::runtime_error(fmt::format(
        "serve: {} is not an endpoints file (expected {{\"measurements\": ..., \"commands\": "
        "...}})", file));
  o->measurements_endpoint = j["measurements"].get<std::string>();
  o->commands_endpoint = j["commands"].get<std::string>();
}

CommandRegistrar registrar("serve", [](CLI::App& parent) {
  auto args = std::make_shared<ServeArgs>();
  CLI::App* cmd = parent.add_subcommand(
      "serve", "Run a scenario's controller in real time against a plant server");
  cmd->add_option("scenario", args->scenario, "Scenario YAML (its controller, estimator, "
                                              "reference, arm and duration)")
      ->required();
  cmd->add_option("--out,-o", args->out, "Output directory (as softmpc run writes it)")
      ->required();
  auto* ef = cmd->add_option("--endpoints-file", args->endpoints_file,
                             "The plant server's endpoints file (waited for)");
  auto* me = cmd->add_option("--measurements", args->serve.measurements_endpoint,
                             "The plant server's measurement endpoint (e.g. tcp://127.0.0.1:5555)");
  auto* ce = cmd->add_option("--commands", args->serve.commands_endpoint,
                             "The plant server's command endpoint");
  ef->excludes(me)->excludes(ce);
  me->needs(ce);
  ce->needs(me);
  cmd->add_option("--config", args->config, "Serve settings (watchdog, startup timeout)");
  AddRunOverrideOptions(cmd, &args->overrides);
  AddRealtimeOptions(cmd, &args->serve.rt, &args->serve.faults, "command");
  cmd->add_flag("--force", args->force, "Overwrite an existing output directory");
  cmd->add_flag("--quiet,-q", args->quiet, "No progress on stderr");
  cmd->add_flag("--no-plots", args->no_plots, "Skip the gnuplot plots");
  return CommandHandle{cmd, [args]() {
    realtime::ServeOptions o = args->serve;
    const realtime::ServeOptions given = args->serve;
    realtime::ReadServeConfig(ResolveResource(args->config), &o);
    o.faults = given.faults;
    o.rt = given.rt;
    o.quiet = args->quiet;
    if (args->endpoints_file.empty() && o.measurements_endpoint.empty()) {
      fmt::print(stderr, "softmpc serve: give --endpoints-file or --measurements and --commands\n");
      return 2;
    }
    realtime::InstallStopHandlers();
    if (!args->endpoints_file.empty())
      ReadEndpoints(args->endpoints_file, o.startup_timeout_s, &o);
    if (!ApplyRealtimeOrExplain(o.rt, "serve")) return 2;

    WorkflowOptions w = CommonWorkflowOptions(args->quiet, /*allow_large=*/true, args->force,
                                              /*resume=*/false, args->no_plots);
    w.suite.processes = false;           // the loop runs in this process, on its sockets
    w.suite.validate_components = false;  // built once, by the run
    w.suite.loop = [o](const Scenario& s, RunComponents& c) {
      return realtime::ServeClosedLoop(s, c, o);
    };
    const std::vector<ScenarioOverride> overrides = MakeRunOverrides(args->overrides);
    const std::string file = ResolveResource(args->scenario);
    const Scenario s = LoadScenario(file, ResolveResource, overrides);
    const WorkflowResult r = RunAndReport(s.name, file, SingleRun(s), args->out, w,
                                          WithOverrideErrors(DefaultComponentFactory(), overrides));
    if (r.summary.failed > 0) return 1;
    if (!args->quiet) fmt::print("{}", FormatSummaryMarkdown(LoadRuns(args->out)));
    if (r.summary.plant_failures > 0) {
      fmt::print(stderr, "softmpc serve: the run did not complete (stopped early; see "
                         "summary.md); exit status 3\n");
      return 3;
    }
    return 0;
  }};
});

}  // namespace
}  // namespace softmpc::app
