// `softmpc simulate`: open-loop run of a plant under constant or scheduled chamber pressures,
// writing the run's time series as CSV and printing the final q and tip position.
#include <fmt/core.h>
#include <fmt/ranges.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "app/command_registry.h"
#include "app/work_limits_option.h"
#include "plants/estimator.h"
#include "plants/options.h"
#include "plants/plant.h"
#include "plants/plant_factory.h"

namespace softmpc::app {
namespace {

struct SimulateArgs {
  std::string arm = "config/arms/sopra.yaml";
  std::string plant = "cvode";
  std::string pressures;
  std::string schedule;
  std::string out;
  std::string plant_config;
  std::string estimator_config = "config/plants/estimator.yaml";
  double duration = 2.0;
  double dt = 0.01;
  bool duration_given = false;
  bool allow_large = false;
};

double ParseNumber(const std::string& what, std::string text) {
  while (!text.empty() && std::isspace(static_cast<unsigned char>(text.back()))) text.pop_back();
  std::size_t start = 0;
  while (start < text.size() && std::isspace(static_cast<unsigned char>(text[start]))) ++start;
  text = text.substr(start);
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    throw UsageError(fmt::format("{}: '{}' is not a number", what, text));
  }
  if (used != text.size())
    throw UsageError(fmt::format("{}: '{}' is not a number", what, text));
  if (!std::isfinite(v))
    throw UsageError(fmt::format("{}: '{}' is not finite", what, text));
  return v;
}

std::vector<std::string> SplitCommas(const std::string& text) {
  std::vector<std::string> items;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) items.push_back(item);
  if (!text.empty() && text.back() == ',') items.push_back("");
  return items;
}

// n chamber pressures in [0, p_max] (Pa).
Eigen::VectorXd ParsePressures(const std::string& what, const std::vector<std::string>& items,
                               int n, double p_max) {
  if (static_cast<int>(items.size()) != n) {
    throw UsageError(fmt::format(
        "{}: expected {} chamber pressures (3 per segment, Pa), got {}", what, n, items.size()));
  }
  Eigen::VectorXd p(n);
  for (int j = 0; j < n; ++j) {
    p[j] = ParseNumber(what, items[j]);
    if (p[j] < 0 || p[j] > p_max) {
      throw UsageError(fmt::format(
          "{}: chamber pressure {} = {} Pa is outside [0, {}] Pa", what, j, p[j], p_max));
    }
  }
  return p;
}

// Row i holds pressures(i) from time[i] until the next row's time, in one buffer (a vector per
// row doubled the memory of a long schedule).
struct Schedule {
  int nc = 0;
  std::vector<double> time, values;  // values: nc per row
  std::size_t size() const { return time.size(); }
  Eigen::Map<const Eigen::VectorXd> pressures(std::size_t i) const {
    return {values.data() + i * static_cast<std::size_t>(nc), nc};
  }
  void Add(double t, const Eigen::VectorXd& p) {
    time.push_back(t);
    values.insert(values.end(), p.data(), p.data() + p.size());
  }
};

bool ScheduleDataLine(const std::string& line) {
  const std::size_t first = line.find_first_not_of(" \t\r");
  return first != std::string::npos && line[first] != '#';
}

// The rows of the schedule file (its data lines), against max_schedule_rows
// before it is read: linear reading, about 60 bytes a row.
std::int64_t CheckScheduleSize(const std::string& file, int nc, bool allow_large) {
  std::ifstream in(file);
  if (!in) throw std::invalid_argument(fmt::format("--schedule: cannot open '{}'", file));
  std::int64_t rows = 0;
  std::string line;
  bool first = true;
  while (std::getline(in, line)) {
    if (!ScheduleDataLine(line)) continue;
    // A first line starting with a letter is the header (ReadSchedule skips what is not a number).
    if (first && std::isalpha(static_cast<unsigned char>(line[line.find_first_not_of(" \t\r")]))) {
      first = false;
      continue;
    }
    first = false;
    ++rows;
  }
  const WorkLimits limits = LoadAppWorkLimits(allow_large);
  const WorkEstimate e = CheckInputWork(
      "simulate --schedule", fmt::format("the {} rows of {}", rows, file), rows,
      limits.max_schedule_rows, "max_schedule_rows", rows * 2e-6,
      rows * (8.0 * (nc + 1) + 16.0), limits);
  if (!e.exceeded.empty())
    fmt::print(stderr, "softmpc simulate: the schedule is beyond the work limits ({}), reading it "
                       "anyway\n", e.exceeded);
  return rows;
}

// CSV rows "time_s, p0, …, p{n-1}" (Pa; chambers numbered from 0 everywhere the CLI shows them); a first line that is not numeric is a header. Row i
// holds from its time until the next row's; before the first row the pressures are zero.
Schedule ReadSchedule(const std::string& file, int n, double p_max, std::int64_t expected_rows) {
  std::ifstream in(file);
  if (!in) throw std::invalid_argument(fmt::format("--schedule: cannot open '{}'", file));
  Schedule rows;
  rows.nc = n;
  rows.time.reserve(static_cast<std::size_t>(expected_rows));
  rows.values.reserve(static_cast<std::size_t>(expected_rows) * n);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (!ScheduleDataLine(line)) continue;
    std::vector<std::string> items = SplitCommas(line);
    if (rows.size() == 0 && line_no == 1) {
      try {
        ParseNumber("", items[0]);
      } catch (const std::invalid_argument&) {
        continue;  // header
      }
    }
    const std::string where = fmt::format("--schedule {} line {}", file, line_no);
    if (static_cast<int>(items.size()) != n + 1) {
      throw std::invalid_argument(fmt::format("{}: expected time_s and {} pressures, got {} fields",
                                              where, n, items.size()));
    }
    double time = 0;
    Eigen::VectorXd pressures;
    try {  // a bad cell is the data file's error (exit status 1), not the command line's
      time = ParseNumber(where, items[0]);
      pressures = ParsePressures(where, {items.begin() + 1, items.end()}, n, p_max);
    } catch (const UsageError& e) {
      throw std::invalid_argument(e.what());
    }
    if (time < 0) throw std::invalid_argument(fmt::format("{}: negative time", where));
    if (rows.size() > 0 && time <= rows.time.back()) {
      throw std::invalid_argument(fmt::format("{}: times must increase", where));
    }
    rows.Add(time, pressures);
  }
  if (rows.size() == 0) throw std::invalid_argument(fmt::format("--schedule: '{}' has no rows", file));
  return rows;
}

std::string DefaultPlantConfig(const std::string& plant) {
  const std::string resolved = ResolveResource("config/plants/" + plant + ".yaml");
  return std::filesystem::exists(resolved) ? resolved : std::string();
}

int RunSimulate(const SimulateArgs& args) {
  if (!(args.dt > 0) || !std::isfinite(args.dt))
    throw UsageError("--dt: must be a number > 0");
  const ArmModel model = ArmModel::FromYaml(ResolveResource(args.arm));
  const int nc = model.num_chambers();
  if (args.pressures.empty() == args.schedule.empty()) {
    throw UsageError("give exactly one of --pressures and --schedule");
  }
  Schedule schedule;
  schedule.nc = nc;
  if (!args.pressures.empty()) {
    schedule.Add(0.0, ParsePressures("--pressures", SplitCommas(args.pressures), nc, model.p_max()));
  } else {
    const std::int64_t rows = CheckScheduleSize(args.schedule, nc, args.allow_large);
    schedule = ReadSchedule(args.schedule, nc, model.p_max(), rows);
  }
  double duration = args.duration;
  if (!args.duration_given && !args.schedule.empty()) duration = schedule.time.back() + 1.0;
  if (!(duration > 0) || !std::isfinite(duration))
    throw UsageError("--duration: must be a number > 0");
  {
    const WorkEstimate e =
        CheckOpenLoopWork("simulate --duration/--dt", duration / args.dt, args.plant,
                          args.out.empty() ? 0 : 400, LoadAppWorkLimits(args.allow_large));
    if (!e.exceeded.empty())
      fmt::print(stderr, "softmpc simulate: beyond the work limits ({}), running anyway: {}\n",
                 e.exceeded, e.Describe());
  }

  const std::string plant_config = args.plant_config.empty() ? DefaultPlantConfig(args.plant)
                                                             : ResolveResource(args.plant_config);
  std::unique_ptr<Plant> plant = MakePlant(args.plant, model, plant_config);
  const std::string est_file = ResolveResource(args.estimator_config);
  const EstimatorOptions est_options =
      std::filesystem::exists(est_file) ? LoadEstimatorOptions(est_file) : EstimatorOptions{};
  StateEstimator estimator(model, est_options);

  std::ofstream csv;
  if (!args.out.empty()) {
    csv.open(args.out);
    if (!csv) throw std::invalid_argument(fmt::format("--out: cannot write '{}'", args.out));
    std::vector<std::string> cols = {"time_s"};
    for (int j = 0; j < nc; ++j) cols.push_back(fmt::format("p_cmd{}_Pa", j));
    for (int j = 0; j < nc; ++j) cols.push_back(fmt::format("p_meas{}_Pa", j));
    for (int s = 1; s <= model.num_segments(); ++s) {
      const std::string name = s == model.num_segments() ? "tip" : fmt::format("seg{}_end", s - 1);
      for (const char* axis : {"x", "y", "z"}) cols.push_back(fmt::format("{}_{}_m", name, axis));
    }
    for (int i = 0; i < model.nq(); ++i) cols.push_back(fmt::format("q{}_rad", i));
    for (int i = 0; i < model.nq(); ++i) cols.push_back(fmt::format("dq{}_radps", i));
    const bool has_truth = plant->Measure().q_true.size() > 0;
    if (has_truth) {
      for (int i = 0; i < model.nq(); ++i) cols.push_back(fmt::format("q_true{}_rad", i));
    }
    cols.push_back("contacts");
    cols.push_back("status");
    csv << fmt::format("{}\n", fmt::join(cols, ","));
  }

  Eigen::VectorXd command = Eigen::VectorXd::Zero(nc);
  // The schedule's times increase (ReadSchedule) and the steps' times too: one pass over the
  // rows for the whole run (it scanned every row every step: quadratic in a long schedule).
  std::size_t next_row = 0;
  Eigen::VectorXd scheduled = Eigen::VectorXd::Zero(nc);
  auto command_at = [&](double t) {
    while (next_row < schedule.size() && schedule.time[next_row] <= t + 1e-9 * args.dt)
      scheduled = schedule.pressures(next_row++);
    return scheduled;
  };
  auto log_row = [&](const Measurement& m, const Eigen::VectorXd& cmd, StepStatus status) {
    estimator.Update(m);
    if (!csv.is_open()) return;
    std::vector<double> v;
    for (int j = 0; j < nc; ++j) v.push_back(cmd[j]);
    for (int j = 0; j < nc; ++j) v.push_back(m.chamber_pressures[j]);
    for (int s = 1; s <= model.num_segments(); ++s) {
      for (int a = 0; a < 3; ++a) v.push_back(m.frames[s].translation()[a]);
    }
    for (int i = 0; i < model.nq(); ++i) v.push_back(estimator.q()[i]);
    for (int i = 0; i < model.nq(); ++i) v.push_back(estimator.dq()[i]);
    for (int i = 0; i < m.q_true.size(); ++i) v.push_back(m.q_true[i]);
    v.push_back(static_cast<double>(plant->contacts().size()));
    // Time to 12 digits: the plant's clock sums the steps, so its last bits are rounding.
    csv << fmt::format("{:.12g},{:.17g},{}\n", m.time_s, fmt::join(v, ","), ToString(status));
  };

  // Row k pairs the measurement at t_k with the command issued at t_k (held until t_{k+1}), the
  // same convention as the closed-loop run logs; its status is that of the step reaching t_k.
  const long steps = std::max(1L, std::lround(duration / args.dt));
  StepStatus status = StepStatus::kOk;
  for (long k = 0;; ++k) {
    command = command_at(k * args.dt);
    log_row(plant->Measure(), command, status);
    if (k == steps) break;
    status = plant->Step(args.dt, command);
    if (status == StepStatus::kIntegratorFailure) {
      log_row(plant->Measure(), command, status);
      fmt::print(stderr, "softmpc simulate: the {} plant's integrator failed at t = {} s\n",
                 plant->name(), plant->time());
      return 3;
    }
  }
  const Measurement& m = plant->Measure();
  const bool truth = m.q_true.size() > 0;
  const Eigen::VectorXd q = truth ? m.q_true : estimator.q();
  const Eigen::Vector3d tip = m.frames.back().translation();
  if (csv.is_open()) fmt::print("wrote {} rows to {}\n", steps + 1, args.out);
  fmt::print("final time_s: {:.6g}\n", plant->time());
  fmt::print("final q_rad ({}): {:.9g}\n", truth ? "true" : "estimated from frames",
             fmt::join(q, ", "));
  fmt::print("final tip_m: {:.9g}, {:.9g}, {:.9g}\n", tip.x(), tip.y(), tip.z());
  return 0;
}

const CommandRegistrar kSimulate("simulate", [](CLI::App& parent) {
  auto args = std::make_shared<SimulateArgs>();
  CLI::App* sub = parent.add_subcommand(
      "simulate",
      "Open-loop run of a plant under constant or scheduled chamber pressures (CSV time series)");
  sub->add_option("--arm", args->arm, "Arm YAML file")->capture_default_str();
  sub->add_option("--plant", args->plant, "Plant: cvode, bullet or twin")
      ->check(CLI::IsMember({"cvode", "bullet", "twin"}))
      ->capture_default_str();
  sub->add_option("--pressures", args->pressures,
                  "Constant chamber pressures p0,...,p{N-1} (Pa, each in [0, p_max]): chambers "
                  "numbered from 0, base segment first, 3 per segment, as the CSV columns "
                  "p_cmd0_Pa... and the messages number them");
  sub->add_option("--schedule", args->schedule,
                  "Piecewise-constant schedule CSV: time_s,p0,...,p{N-1} per row (chambers from "
                  "0, as --pressures; optional header)");
  auto* duration =
      sub->add_option("--duration", args->duration,
                      "Simulated time (s); default 2, or the schedule's last time + 1");
  sub->add_option("--dt", args->dt, "Command and log period (s)")->capture_default_str();
  sub->add_option("--out", args->out, "Write the time series to this CSV file");
  sub->add_option("--plant-config", args->plant_config,
                  "Plant options YAML (default config/plants/<plant>.yaml)");
  sub->add_option("--estimator-config", args->estimator_config, "State estimator options YAML")
      ->capture_default_str();
  AddAllowLargeFlag(sub, &args->allow_large);
  return CommandHandle{sub, [args, duration] {
                         args->duration_given = duration->count() > 0;
                         return RunSimulate(*args);
                       }};
});

}  // namespace
}  // namespace softmpc::app
