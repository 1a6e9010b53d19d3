// `softmpc plant-server SCENARIO --out DIR [--endpoints-file F]`: the scenario's plant in
// wall-clock real time behind the transport (docs/realtime.md), until SIGINT/SIGTERM or
// --run-for.
#include <fmt/core.h>

#include <memory>

#include "app/cli_checks.h"
#include "app/command_registry.h"
#include "app/realtime_options.h"
#include "app/run_overrides.h"
#include "experiments/components.h"
#include "realtime/plant_server.h"
#include "realtime/served_controller.h"

namespace softmpc::app {
namespace {

struct PlantServerArgs {
  std::string scenario, config = "config/realtime/plant_server.yaml";
  realtime::PlantServerOptions server;
  RunOverrideArgs overrides;
};

CommandRegistrar registrar("plant-server", [](CLI::App& parent) {
  auto args = std::make_shared<PlantServerArgs>();
  CLI::App* cmd = parent.add_subcommand(
      "plant-server", "Run a scenario's plant in wall-clock real time behind the transport");
  cmd->add_option("scenario", args->scenario, "Scenario YAML (its plant, arm, initial state, seed)")
      ->required();
  cmd->add_option("--out,-o", args->server.out, "Output directory (plant_log.csv, plant_meta.json)")
      ->required();
  cmd->add_option("--measurements", args->server.measurements_endpoint,
                  "Endpoint to bind for measurements (default tcp://127.0.0.1:*, a free port)");
  cmd->add_option("--commands", args->server.commands_endpoint,
                  "Endpoint to bind for commands (default tcp://127.0.0.1:*)");
  cmd->add_option("--endpoints-file", args->server.endpoints_file,
                  "Write the bound endpoints here (JSON) for softmpc serve --endpoints-file");
  cmd->add_option("--config", args->config,
                  "Plant server settings (sensor rate, command timeout, safe pressures)");
  cmd->add_option("--run-for", args->server.duration_s, "Stop after this many seconds (default: "
                                                         "at SIGINT/SIGTERM)")
      ->check(NumberIn(0));
  cmd->add_option("--freeze-after", args->server.freeze_after_s,
                  "Fault: from this time (s) on, re-send the last measurement (a frozen sensor; "
                  "default: never)")
      ->check(NumberIn(0))
      ->default_str("");
  cmd->add_flag("--quiet,-q", args->server.quiet, "No messages on stderr");
  AddRunOverrideOptions(cmd, &args->overrides);
  AddRealtimeOptions(cmd, &args->server.rt, &args->server.faults, "measurement");
  return CommandHandle{cmd, [args]() {
    realtime::PlantServerOptions o = args->server;
    realtime::ReadPlantServerConfig(ResolveResource(args->config), &o);
    const std::vector<ScenarioOverride> overrides = MakeRunOverrides(args->overrides);
    const std::string file = ResolveResource(args->scenario);
    const Scenario s = LoadScenario(file, ResolveResource, overrides);
    RunComponents c = WithOverrideErrors(DefaultComponentFactory(), overrides)(s);
    // The arm file's safe pressures, where it gives them, over the config's.
    const Eigen::VectorXd safe = realtime::ArmSafePressures(s.arm_file);
    if (safe.size() > 0) o.safe_pressures_pa = safe;
    realtime::InstallStopHandlers();
    if (!ApplyRealtimeOrExplain(o.rt, "plant-server")) return 2;
    return realtime::RunPlantServer(c, s.plant_step_s, o);
  }};
});

}  // namespace
}  // namespace softmpc::app
