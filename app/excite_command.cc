// `softmpc excite`: runs a safe excitation schedule (identification/excitation.h) open loop on a
// plant and writes the run log `softmpc identify` reads.
//
// Row k of the log: the measurement at t_k (q and q̇ from the state estimator on the
// motion-capture frames, measured chamber pressures) and the command issued at t_k, held over
// [t_k, t_k+1).
//
// The plant's sensor seed (its noise, the twin's disturbance) is the schedule's --seed.
//
// Beside the log, LOG.excitation.yaml records what made it (the plant's name, type and options
// file, the arm, the schedule's kind, seed and limits): the figure learned reads it to check
// that a model's fit data are excitation runs of the plant it is evaluated on, with seeds the
// evaluation does not use.
#include <fmt/core.h>
#include <yaml-cpp/yaml.h>

#include <cstring>

#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>

#include "app/command_registry.h"
#include "app/work_limits_option.h"
#include "identification/excitation.h"
#include "identification/log.h"
#include "model/arm_model.h"
#include "plants/estimator.h"
#include "plants/options.h"
#include "plants/plant.h"
#include "plants/plant_factory.h"
#include "reports/learned.h"

namespace softmpc::app {
namespace {

struct ExciteArgs {
  std::string arm = "config/arms/sopra.yaml";
  std::string plant = "cvode";
  std::string plant_config;
  std::string estimator_config = "config/plants/estimator.yaml";
  std::string kind = "multisine";
  std::string out;
  std::string plant_name;  ///< recorded in the sidecar ("" = the plant type)
  ExcitationOptions excitation;
  bool p_high_given = false;
  bool allow_large = false;
};

int RunExcite(ExciteArgs args) {
  const ArmModel model = ArmModel::FromYaml(ResolveResource(args.arm));
  args.excitation.kind = ParseExcitationKind(args.kind);
  if (!args.p_high_given) args.excitation.p_high_pa = std::min(args.excitation.p_high_pa, model.p_max());
  if (args.excitation.p_high_pa > model.p_max())
    throw UsageError(fmt::format("--p-high {} Pa is above the arm's p_max {} Pa",
                                            args.excitation.p_high_pa, model.p_max()));
  std::string why;
  const ExcitationOptions& e = args.excitation;
  if (!(2 * e.fade_s < e.duration_s))
    throw UsageError(fmt::format(
        "excite: --duration {:g} s is too short for the {:g} s fade in and the {:g} s fade out "
        "(it must be longer than {:g} s)",
        e.duration_s, e.fade_s, e.fade_s, 2 * e.fade_s));
  if (!e.IsValid(&why)) {
    // The library names its option fields; the user typed flags.
    static const std::pair<const char*, const char*> kFlagOf[] = {
        {"max_rate_pa_per_s", "--max-rate"}, {"sample_time_s", "--dt"},
        {"duration_s", "--duration"},        {"p_low_pa", "--p-low"},
        {"p_high_pa", "--p-high"},           {"f_min_hz", "--f-min"},
        {"f_max_hz", "--f-max"}};
    for (const auto& [field, flag] : kFlagOf)
      for (size_t at; (at = why.find(field)) != std::string::npos;)
        why.replace(at, std::strlen(field), flag);
    throw UsageError("excite: " + why);
  }
  {
    const WorkEstimate e = CheckOpenLoopWork(
        "excite --duration/--dt", args.excitation.duration_s / args.excitation.sample_time_s,
        args.plant, 8.0 * (2 * model.nq() + 2 * model.num_chambers() + 1) * 2,
        LoadAppWorkLimits(args.allow_large));
    if (!e.exceeded.empty())
      fmt::print(stderr, "softmpc excite: beyond the work limits ({}), running anyway: {}\n",
                 e.exceeded, e.Describe());
  }
  const ExcitationSchedule sched = MakeExcitation(model.num_chambers(), args.excitation);
  if (!CheckExcitation(sched, args.excitation, &why))
    throw std::logic_error("excitation schedule violates its limits: " + why);

  std::string plant_config = args.plant_config;
  if (plant_config.empty()) {
    const std::string def = ResolveResource("config/plants/" + args.plant + ".yaml");
    if (std::filesystem::exists(def)) plant_config = def;
  } else {
    plant_config = ResolveResource(plant_config);
  }
  // The plant's own random draws (sensor noise, the twin's disturbance) from the schedule's seed,
  // as a run's from its scenario seed: an excitation of seed s shares no draws with the runs of
  // other seeds.
  const std::string options_source = plant_config.empty() ? "the in-class plant options" : plant_config;
  std::unique_ptr<Plant> plant = MakePlant(
      args.plant, model, plant_config.empty() ? YAML::Node() : LoadPlantOptionsYaml(plant_config),
      {}, std::uint64_t{args.excitation.seed}, options_source, options_source);
  const std::string est_file = ResolveResource(args.estimator_config);
  StateEstimator estimator(model, std::filesystem::exists(est_file)
                                      ? LoadEstimatorOptions(est_file)
                                      : EstimatorOptions{});
  const int n = static_cast<int>(sched.time.size());
  TimeSeriesLog log;
  log.time = sched.time;
  log.p_cmd = sched.pressures;
  log.q.resize(n, model.nq());
  log.dq.resize(n, model.nq());
  log.p_meas.resize(n, model.num_chambers());
  for (int k = 0; k < n; ++k) {
    if (k > 0) {
      const StepStatus status = plant->Step(sched.time[k] - sched.time[k - 1],
                                            sched.pressures.row(k - 1).transpose());
      if (status != StepStatus::kOk) {
        fmt::print(stderr, "softmpc excite: plant step failed ({}) at t = {} s\n",
                   ToString(status), plant->time());
        return 3;
      }
    }
    const Measurement& m = plant->Measure();
    estimator.Update(m);
    log.q.row(k) = estimator.q().transpose();
    log.dq.row(k) = estimator.dq().transpose();
    log.p_meas.row(k) = m.chamber_pressures.transpose();
  }
  WriteRunLog(log, args.out);
  const std::string record = ExcitationRecordFile(args.out);
  {
    ExcitationRecord x;
    x.plant_name = args.plant_name.empty() ? args.plant : args.plant_name;
    x.plant = args.plant;
    x.plant_config = plant_config;
    x.arm = args.arm;
    x.kind = ToString(args.excitation.kind);
    x.seed = args.excitation.seed;
    x.duration_s = args.excitation.duration_s;
    x.sample_time_s = args.excitation.sample_time_s;
    WriteExcitationRecord(x, args.out);
  }
  fmt::print("{} excitation on the {} plant: {} samples over {} s, pressures in [{}, {}] Pa, "
             "rate limit {} Pa/s\nwrote {} and {}\n",
             ToString(args.excitation.kind), plant->name(), n, sched.time[n - 1],
             args.excitation.p_low_pa, args.excitation.p_high_pa,
             args.excitation.max_rate_pa_per_s, args.out, record);
  return 0;
}

const CommandRegistrar kExcite("excite", [](CLI::App& parent) {
  auto args = std::make_shared<ExciteArgs>();
  CLI::App* sub = parent.add_subcommand(
      "excite", "Run a safe excitation schedule open loop on a plant and log it for identify");
  auto& e = args->excitation;
  sub->add_option("--arm", args->arm, "Arm YAML file")->capture_default_str();
  sub->add_option("--plant", args->plant, "Plant: cvode, bullet or twin")
      ->check(CLI::IsMember({"cvode", "bullet", "twin"}))
      ->capture_default_str();
  sub->add_option("--plant-config", args->plant_config,
                  "Plant options YAML (default config/plants/<plant>.yaml)");
  sub->add_option("--estimator-config", args->estimator_config, "State estimator options YAML")
      ->capture_default_str();
  sub->add_option("--kind", args->kind, "steps, chirp or multisine")
      ->check(CLI::IsMember({"steps", "chirp", "multisine"}))
      ->capture_default_str();
  sub->add_option("--duration", e.duration_s, "Length of the run (s)")->capture_default_str();
  sub->add_option("--dt", e.sample_time_s, "Command and log period (s)")->capture_default_str();
  sub->add_option("--p-low", e.p_low_pa, "Lower chamber pressure (Pa)")->capture_default_str();
  auto* high = sub->add_option("--p-high", e.p_high_pa,
                               "Upper chamber pressure (Pa, default min(50 kPa, p_max))");
  sub->add_option("--max-rate", e.max_rate_pa_per_s, "Chamber pressure rate limit (Pa/s)")
      ->capture_default_str();
  sub->add_option("--f-min", e.f_min_hz, "Lowest frequency (Hz, chirp/multisine)")
      ->capture_default_str();
  sub->add_option("--f-max", e.f_max_hz, "Highest frequency (Hz, chirp/multisine)")
      ->capture_default_str();
  sub->add_option("--seed", e.seed, "Random seed (steps/multisine; also the plant's sensor seed)")->capture_default_str();
  sub->add_option("--out", args->out, "Run log CSV to write")->required();
  sub->add_option("--plant-name", args->plant_name,
                  "The plant's name recorded beside the log (default: the plant type)");
  AddAllowLargeFlag(sub, &args->allow_large);
  return CommandHandle{sub, [args, high] {
                         args->p_high_given = high->count() > 0;
                         return RunExcite(*args);
                       }};
});

}  // namespace
}  // namespace softmpc::app
