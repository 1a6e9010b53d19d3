#include "experiments/work_limits.h"

#include <fmt/core.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>
#include <tuple>

#include "common/json_reader.h"
#include "model/arm_model.h"

namespace softmpc {

using nlohmann::json;

WorkLimits LoadWorkLimits(const std::string& file) {
  const json doc = LoadYamlFileAsJson(file);
  const JsonReader r(file);
  r.CheckKeys(doc, "",
              {"max_samples", "max_plant_steps", "max_horizon", "max_links_per_segment",
               "max_sections", "max_estimated_s", "max_estimated_bytes", "plant_step_cost_s",
               "controller_step_cost_s", "bytes_per_sample", "max_log_rows", "max_schedule_rows",
               "log_row_cost_s", "log_second_cost_s", "log_row_bytes"});
  WorkLimits l;
  auto count = [&](const char* key, std::int64_t max) -> std::int64_t {
    const std::int64_t v = r.Integer(doc.at(key), key);
    if (v < 1 || v > max) r.Fail(key, fmt::format("must be in [1, {}], got {}", max, v));
    return v;
  };
  if (r.Has(doc, "max_samples")) l.max_samples = count("max_samples", 1000000000);
  if (r.Has(doc, "max_plant_steps")) l.max_plant_steps = count("max_plant_steps", 1000000000000);
  if (r.Has(doc, "max_horizon")) l.max_horizon = static_cast<int>(count("max_horizon", 1000000));
  if (r.Has(doc, "max_links_per_segment"))
    l.max_links_per_segment = static_cast<int>(count("max_links_per_segment", 1000000));
  if (r.Has(doc, "max_sections")) l.max_sections = static_cast<int>(count("max_sections", 1000000));
  if (r.Has(doc, "max_log_rows")) l.max_log_rows = count("max_log_rows", 1000000000);
  if (r.Has(doc, "max_schedule_rows")) l.max_schedule_rows = count("max_schedule_rows", 1000000000);
  if (r.Has(doc, "max_estimated_s"))
    l.max_estimated_s = r.Positive(doc.at("max_estimated_s"), "max_estimated_s");
  if (r.Has(doc, "max_estimated_bytes"))
    l.max_estimated_bytes = r.Positive(doc.at("max_estimated_bytes"), "max_estimated_bytes");
  if (r.Has(doc, "bytes_per_sample"))
    l.bytes_per_sample = r.Positive(doc.at("bytes_per_sample"), "bytes_per_sample");
  auto costs = [&](const char* key, std::map<std::string, double>* out, bool zero_ok = false) {
    if (!r.Has(doc, key)) return;
    const json& m = doc.at(key);
    if (!m.is_object()) r.Fail(key, "expected a mapping type: seconds");
    out->clear();
    for (const auto& [k, v] : m.items()) {
      const std::string at = JsonReader::Join(key, k);
      const double x = r.Number(v, at);
      if (!(zero_ok ? x >= 0 : x > 0)) r.Fail(at, zero_ok ? "must be >= 0" : "must be > 0");
      (*out)[k] = x;
    }
    if (!out->count("default")) r.Fail(JsonReader::Join(key, "default"), "missing required key");
  };
  costs("plant_step_cost_s", &l.plant_step_cost_s);
  costs("controller_step_cost_s", &l.controller_step_cost_s);
  costs("log_row_cost_s", &l.log_row_cost_s);
  costs("log_second_cost_s", &l.log_second_cost_s, true);
  costs("log_row_bytes", &l.log_row_bytes);
  return l;
}

std::string HumanSeconds(double s) {
  if (s < 120) return fmt::format("{:.2g} s", s);
  if (s < 7200) return fmt::format("{:.3g} min", s / 60);
  if (s < 2 * 86400) return fmt::format("{:.3g} h", s / 3600);
  return fmt::format("{:.3g} days", s / 86400);
}

std::string HumanBytes(double b) {
  if (b < 1e6) return fmt::format("{:.3g} kB", b / 1e3);
  if (b < 1e9) return fmt::format("{:.3g} MB", b / 1e6);
  return fmt::format("{:.3g} GB", b / 1e9);
}

std::string WorkEstimate::Describe() const {
  return fmt::format("{} samples, {} plant steps: about {} of compute and {} of memory", samples,
                     plant_steps, HumanSeconds(seconds), HumanBytes(bytes));
}

double CostOf(const std::map<std::string, double>& costs, const std::string& type) {
  const auto it = costs.find(type);
  if (it != costs.end()) return it->second;
  const auto d = costs.find("default");
  return d != costs.end() ? d->second : 0;
}

namespace {

double Cost(const std::map<std::string, double>& costs, const std::string& type) {
  return CostOf(costs, type);
}

int OptionInt(const json& options, const char* key) {
  if (!options.is_object() || !options.contains(key)) return 0;
  const json& v = options[key];
  if (v.is_number_integer()) {
    const auto i = v.get<std::int64_t>();
    return i > 1000000000 ? 1000000000 : i < 0 ? 0 : static_cast<int>(i);
  }
  return 0;
}

// The sections of the arm in `file` (0 if it does not load: reported when the run's components
// are built), kept per file, size and modification time: a suite's runs share one arm, and
// parsing it per run was half of a 1e5-run suite's checks.
int ArmSections(const std::string& file) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) return 0;
  const auto size = fs::file_size(file, ec);
  const auto mtime = fs::last_write_time(file, ec).time_since_epoch().count();
  static std::mutex mutex;
  static std::map<std::string, std::tuple<std::uintmax_t, long long, int>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  if (auto it = cache.find(file); it != cache.end() && std::get<0>(it->second) == size &&
                                  std::get<1>(it->second) == static_cast<long long>(mtime))
    return std::get<2>(it->second);
  int sections = 0;
  try {
    const ArmParams arm = LoadArmParams(file);
    for (const auto& seg : arm.segments) sections += seg.sections;
  } catch (const ConfigError&) {
    return 0;
  }
  cache[file] = {size, static_cast<long long>(mtime), sections};
  return sections;
}

}  // namespace

WorkEstimate EstimateWork(const Scenario& s, const WorkLimits& l) {
  WorkEstimate e;
  e.samples = s.control_steps();
  const double plant_steps = std::ceil(s.duration_s / s.plant_step_s - 1e-6);
  e.plant_steps = plant_steps > 9e15 ? static_cast<std::int64_t>(9e15)
                                     : static_cast<std::int64_t>(std::max(1.0, plant_steps));
  e.horizon = OptionInt(s.controller.options, "horizon");
  e.links_per_segment = OptionInt(s.plant.options, "links_per_segment");
  e.sections = ArmSections(s.arm_file);
  const double section_scale = e.sections > 0 ? e.sections / 2.0 : 1.0;
  const double link_scale = e.links_per_segment > 0 ? e.links_per_segment / 8.0 : 1.0;
  const double horizon_scale = e.horizon > 0 ? e.horizon / 7.0 : 1.0;
  e.seconds = static_cast<double>(e.plant_steps) * Cost(l.plant_step_cost_s, s.plant.type) *
                  section_scale * link_scale +
              static_cast<double>(e.samples) * Cost(l.controller_step_cost_s, s.controller.type) *
                  horizon_scale * section_scale;
  e.bytes = static_cast<double>(e.samples) * l.bytes_per_sample;
  std::string over;
  auto add = [&](const std::string& what) { over += (over.empty() ? "" : ", ") + what; };
  if (e.samples > l.max_samples)
    add(fmt::format("{} samples > max_samples {}", e.samples, l.max_samples));
  if (e.plant_steps > l.max_plant_steps)
    add(fmt::format("{} plant steps > max_plant_steps {}", e.plant_steps, l.max_plant_steps));
  if (e.horizon > l.max_horizon)
    add(fmt::format("horizon {} > max_horizon {}", e.horizon, l.max_horizon));
  if (e.links_per_segment > l.max_links_per_segment)
    add(fmt::format("links_per_segment {} > max_links_per_segment {}", e.links_per_segment,
                    l.max_links_per_segment));
  if (e.sections > l.max_sections)
    add(fmt::format("{} arm sections > max_sections {}", e.sections, l.max_sections));
  if (e.seconds > l.max_estimated_s)
    add(fmt::format("estimated {} > max_estimated_s {}", HumanSeconds(e.seconds),
                    HumanSeconds(l.max_estimated_s)));
  if (e.bytes > l.max_estimated_bytes)
    add(fmt::format("estimated {} > max_estimated_bytes {}", HumanBytes(e.bytes),
                    HumanBytes(l.max_estimated_bytes)));
  e.exceeded = over;
  return e;
}

WorkEstimate CheckWork(const std::string& run_id, const Scenario& s, const WorkLimits& l) {
  const WorkEstimate e = EstimateWork(s, l);
  if (!e.exceeded.empty() && !l.allow_large) {
    throw std::runtime_error(fmt::format(
        "run {} ({}) exceeds the work limits (config/limits.yaml): {}; estimate: {}. Pass "
        "--allow-large to run it anyway",
        run_id, s.source, e.exceeded, e.Describe()));
  }
  return e;
}

WorkEstimate CheckOpenLoopWork(const std::string& command, double samples,
                               const std::string& plant_type, double bytes_per_sample,
                               const WorkLimits& l) {
  if (!(samples <= kMaxControlSteps)) {
    throw std::invalid_argument(
        fmt::format("{}: {:.3g} samples, more than the {:.0e} any run may have", command, samples,
                    kMaxControlSteps));
  }
  WorkEstimate e;
  e.samples = static_cast<std::int64_t>(std::ceil(samples));
  e.plant_steps = e.samples;
  e.seconds = samples * Cost(l.plant_step_cost_s, plant_type);
  e.bytes = samples * bytes_per_sample;
  if (e.samples > l.max_samples)
    e.exceeded = fmt::format("{} samples > max_samples {}", e.samples, l.max_samples);
  if (e.seconds > l.max_estimated_s) {
    e.exceeded += fmt::format("{}estimated {} > max_estimated_s {}", e.exceeded.empty() ? "" : ", ",
                              HumanSeconds(e.seconds), HumanSeconds(l.max_estimated_s));
  }
  if (!e.exceeded.empty() && !l.allow_large) {
    throw std::invalid_argument(
        fmt::format("{}: exceeds the work limits (config/limits.yaml): {}; estimate: {}. Pass "
                    "--allow-large to run it anyway",
                    command, e.exceeded, e.Describe()));
  }
  return e;
}

WorkEstimate CheckInputWork(const std::string& command, const std::string& what,
                            std::int64_t rows, std::int64_t max_rows, const char* max_key,
                            double seconds, double bytes, const WorkLimits& l) {
  WorkEstimate e;
  e.samples = rows;
  e.seconds = seconds;
  e.bytes = bytes;
  std::string over;
  auto add = [&](const std::string& s) { over += (over.empty() ? "" : ", ") + s; };
  if (rows > max_rows) add(fmt::format("{} rows > {} {}", rows, max_key, max_rows));
  if (seconds > l.max_estimated_s)
    add(fmt::format("estimated {} > max_estimated_s {}", HumanSeconds(seconds),
                    HumanSeconds(l.max_estimated_s)));
  if (bytes > l.max_estimated_bytes)
    add(fmt::format("estimated {} > max_estimated_bytes {}", HumanBytes(bytes),
                    HumanBytes(l.max_estimated_bytes)));
  e.exceeded = over;
  if (!over.empty() && !l.allow_large)
    throw std::invalid_argument(fmt::format(
        "{}: {} exceed the work limits (config/limits.yaml): {}; estimate: about {} of compute "
        "and {} of memory. Pass --allow-large to run it anyway",
        command, what, over, HumanSeconds(seconds), HumanBytes(bytes)));
  return e;
}

}  // namespace softmpc
