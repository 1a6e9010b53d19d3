// `softmpc freerun`: the free-run check (experiments/free_run.h). Replays real logs' commanded
// pressures open loop, window by window from the logs' states, on the nominal arm, the identified
// arm and the twin (over seeds), and prints the simulation error of q per window length.
#include <fmt/core.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "app/cli_checks.h"
#include "app/command_registry.h"
#include "experiments/free_run.h"
#include "identification/log.h"
#include "model/arm_model.h"
#include "plants/options.h"
#include "plants/plant_factory.h"

namespace softmpc::app {
namespace {

struct FreeRunArgs {
  std::vector<std::string> logs;
  std::string arm = "config/arms/sopra_mirrored.yaml";
  std::string twin = "config/plants/twin.yaml";
  std::vector<std::string> plants = {"nominal", "identified", "twin"};
  int seeds = 5;
  std::string out;
  FreeRunOptions options;
};

// The twin's options with every part off: the cvode plant on the twin's (identified) arm, or,
// with `nominal`, on the controller's arm itself.
YAML::Node PartsOff(const YAML::Node& twin, bool nominal) {
  YAML::Node o = YAML::Clone(twin);
  for (const char* part : {"damping", "disturbance", "valve_response", "measurement"})
    o[part]["enabled"] = false;
  if (nominal) o.remove("mismatch");
  return o;
}

int RunFreeRunCommand(const FreeRunArgs& args) {
  const ArmModel arm = ArmModel::FromYaml(ResolveResource(args.arm));
  const std::string twin_file = ResolveResource(args.twin);
  const YAML::Node twin = LoadPlantOptionsYaml(twin_file);
  std::vector<TimeSeriesLog> logs;
  for (const std::string& file : args.logs) logs.push_back(ReadLog(file));  // all read first
  std::vector<FreeRunPlant> plants;
  for (const std::string& name : args.plants) {
    if (name == "twin") {
      plants.push_back({name,
                        [&arm, twin, twin_file](std::uint64_t seed) {
                          return MakePlant("twin", arm, twin, {}, seed, twin_file, twin_file);
                        },
                        true});
    } else {
      const YAML::Node o = PartsOff(twin, name == "nominal");
      plants.push_back({name,
                        [&arm, o, twin_file](std::uint64_t) {
                          return MakePlant("twin", arm, o, {}, std::nullopt, twin_file, twin_file);
                        },
                        false});
    }
  }
  std::ofstream out_file;
  if (!args.out.empty()) {
    // Opened (its directory made) before the replay, so a bad path fails at once.
    const std::filesystem::path out(args.out);
    if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path());
    out_file.open(out);
    if (!out_file) throw std::runtime_error("--out " + args.out + ": cannot write the file");
  }
  const FreeRunResult result =
      RunFreeRun(logs, plants, args.seeds, args.options,
                 [](const std::string& line) { fmt::print(stderr, "freerun: {}\n", line); });
  fmt::print(
      "Free run: q simulation error (RMS over windows, samples and coordinates, rad); "
      "twin: median [min, max] over {} seeds and the share of the real q inside their "
      "spread\n\n{}",
      args.seeds, FormatFreeRun(result));
  if (!args.out.empty()) {
    out_file << FreeRunCsv(result);
    fmt::print("\nwrote {}\n", args.out);
  }
  return 0;
}

const CommandRegistrar kFreeRun("freerun", [](CLI::App& parent) {
  auto args = std::make_shared<FreeRunArgs>();
  CLI::App* sub = parent.add_subcommand(
      "freerun",
      "Replay real logs' commanded pressures open loop on the nominal arm, the identified arm "
      "and the twin, window by window, and report the simulation error of q");
  sub->add_option("--log", args->logs, "Logs to replay (lab MPC_logger or softmpc run CSV)")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--arm", args->arm, "The controllers' (nominal) arm file")->capture_default_str();
  sub->add_option("--twin", args->twin,
                  "The twin's options (its arm file names the identified arm)")
      ->capture_default_str();
  sub->add_option("--plants", args->plants, "Which of nominal, identified, twin")
      ->check(CLI::IsMember({"nominal", "identified", "twin"}))
      ->capture_default_str();
  sub->add_option("--seeds", args->seeds, "Seeds of the twin")
      ->check(IntegerIn(1, 1000))
      ->capture_default_str();
  sub->add_option("--horizons", args->options.horizons_s, "Window lengths (s)")
      ->capture_default_str();
  sub->add_option("--smoothing-window", args->options.smoothing.half_window_s,
                  "Half window of the start states' smoothing (s; the identification of "
                  "config/arms/sopra_identified.yaml used 0.1)")
      ->capture_default_str();
  sub->add_option("--max-step", args->options.max_step_s, "Plant step (s)")->capture_default_str();
  sub->add_option("--out", args->out, "CSV to write (one row per log, plant, window length, seed)");
  return CommandHandle{sub, [args] { return RunFreeRunCommand(*args); }};
});

}  // namespace
}  // namespace softmpc::app
