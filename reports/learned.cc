#include "reports/learned.h"

#include <fmt/core.h>

#include <fstream>
#include <map>
#include <set>
#include <stdexcept>

#include "common/json_reader.h"

namespace softmpc {

namespace fs = std::filesystem;
using nlohmann::json;

std::string ExcitationRecordFile(const std::string& log) {
  return fs::path(log).replace_extension(".excitation.yaml").string();
}

void WriteExcitationRecord(const ExcitationRecord& x, const std::string& log) {
  const std::string file = ExcitationRecordFile(log);
  std::ofstream f(file);
  if (!f) throw std::runtime_error("cannot write " + file);
  auto quoted = [](const std::string& s) { return json(s).dump(); };
  f << "# What made " << fs::path(log).filename().string() << " (softmpc excite)\n"
    << "excitation:\n"
    << "  plant_name: " << quoted(x.plant_name) << "\n"
    << "  plant: " << quoted(x.plant) << "\n"
    << "  plant_config: " << quoted(x.plant_config) << "\n"
    << "  arm: " << quoted(x.arm) << "\n"
    << "  kind: " << quoted(x.kind) << "\n"
    << "  seed: " << x.seed << "\n"
    << fmt::format("  duration_s: {:.17g}\n  sample_time_s: {:.17g}\n", x.duration_s,
                   x.sample_time_s);
  if (!f) throw std::runtime_error("cannot write " + file);
}

ExcitationRecord ReadExcitationRecord(const std::string& file) {
  if (!fs::is_regular_file(file)) throw std::runtime_error("no excitation record " + file);
  const json doc = LoadYamlFileAsJson(file);
  const JsonReader r(file);
  r.CheckKeys(doc, "", {"excitation"});
  const json& e = r.Require(doc, "", "excitation");
  r.CheckKeys(e, "excitation",
              {"plant_name", "plant", "plant_config", "arm", "kind", "seed", "duration_s",
               "sample_time_s"});
  ExcitationRecord x;
  x.plant_name = r.String(r.Require(e, "excitation", "plant_name"), "excitation.plant_name");
  x.plant = r.String(r.Require(e, "excitation", "plant"), "excitation.plant");
  if (r.Has(e, "plant_config"))
    x.plant_config = r.String(e.at("plant_config"), "excitation.plant_config");
  if (r.Has(e, "arm")) x.arm = r.String(e.at("arm"), "excitation.arm");
  x.kind = r.String(r.Require(e, "excitation", "kind"), "excitation.kind");
  x.seed = r.Integer(r.Require(e, "excitation", "seed"), "excitation.seed");
  x.duration_s = r.Positive(r.Require(e, "excitation", "duration_s"), "excitation.duration_s");
  x.sample_time_s =
      r.Positive(r.Require(e, "excitation", "sample_time_s"), "excitation.sample_time_s");
  return x;
}

namespace {

// The same file, however it is spelled (a missing file: its absolute normal form).
std::string Canonical(const std::string& file) {
  std::error_code ec;
  const fs::path c = fs::weakly_canonical(fs::absolute(file), ec);
  return ec ? fs::absolute(file).lexically_normal().string() : c.string();
}

std::vector<std::string> StringList(const json& node) {
  std::vector<std::string> out;
  if (node.is_array())
    for (const auto& x : node)
      if (x.is_string()) out.push_back(x.get<std::string>());
  return out;
}

// The learned model file of a controller's options and its kind, or {"", ""}.
std::pair<std::string, std::string> LearnedModelOf(const json& options) {
  if (!options.is_object() || !options.contains("model") || !options["model"].is_object())
    return {"", ""};
  const json& m = options["model"];
  for (const char* kind : {"residual", "koopman"})
    if (m.contains(kind) && m[kind].is_string() && !m[kind].get<std::string>().empty())
      return {kind, m[kind].get<std::string>()};
  return {"", ""};
}

}  // namespace

std::vector<LearnedFit> LearnedFits(const std::vector<RunRecord>& runs) {
  // Per plant: the evaluation runs' seeds and the logs they start from.
  std::map<std::string, std::set<long long>> seeds;
  std::set<std::string> initial_logs;
  for (const auto& r : runs) {
    seeds[r.scenario.plant.name].insert(static_cast<long long>(r.scenario.seed));
    if (!r.scenario.initial_log.empty()) initial_logs.insert(Canonical(r.scenario.initial_log));
  }
  std::vector<LearnedFit> fits;
  std::set<std::pair<std::string, std::string>> seen;
  for (const auto& r : runs) {
    const auto [kind, file] = LearnedModelOf(r.scenario.controller.options);
    if (kind.empty()) continue;
    const std::string& plant = r.scenario.plant.name;
    if (!seen.insert({r.scenario.controller.name, plant}).second) continue;
    LearnedFit f{plant, r.scenario.controller.name, kind, file};
    json fit;
    try {
      const json doc = LoadYamlFileAsJson(file);
      if (doc.contains(kind) && doc[kind].contains("fit")) fit = doc[kind]["fit"];
    } catch (const std::exception& e) {
      f.problems.push_back(fmt::format("model {} unreadable: {}", file, e.what()));
      fits.push_back(std::move(f));
      continue;
    }
    f.logs = fit.is_object() && fit.contains("logs") ? StringList(fit["logs"]) : f.logs;
    if (f.logs.empty())
      f.problems.push_back(fmt::format("model {} records no fit logs ({}.fit.logs)", file, kind));
    std::set<std::string> validate;
    if (fit.is_object() && fit.contains("validate"))
      for (const auto& v : StringList(fit["validate"])) validate.insert(Canonical(v));
    for (const auto& log : f.logs) {
      ExcitationRecord x;
      const std::string c = Canonical(log);
      if (!fs::is_regular_file(log)) {
        f.problems.push_back(fmt::format("fit log {} is missing", log));
      } else {
        try {
          x = ReadExcitationRecord(ExcitationRecordFile(log));
          if (x.plant_name != plant)
            f.problems.push_back(fmt::format("fit log {} is an excitation of plant '{}', not of "
                                             "'{}'",
                                             log, x.plant_name, plant));
          if (seeds[plant].count(x.seed))
            f.problems.push_back(fmt::format("fit log {} has seed {}, a seed of the evaluation "
                                             "runs on {}",
                                             log, x.seed, plant));
        } catch (const std::exception& e) {
          f.problems.push_back(
              fmt::format("fit log {} is not a recorded excitation run: {}", log, e.what()));
        }
      }
      if (initial_logs.count(c))
        f.problems.push_back(fmt::format("fit log {} is where an evaluation run starts", log));
      if (validate.count(c))
        f.problems.push_back(fmt::format("fit log {} is also one the model was scored on", log));
      f.records.push_back(x);
    }
    fits.push_back(std::move(f));
  }
  return fits;
}

std::string FormatLearnedFitsCsv(const std::vector<LearnedFit>& fits) {
  std::string csv =
      "plant,controller,kind,model,log,excitation_plant,excitation_kind,excitation_seed,"
      "duration_s,problems\n";
  auto q = [](const std::string& s) {
    std::string out = "\"";
    for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
    return out + "\"";
  };
  for (const auto& f : fits) {
    std::string problems;
    for (const auto& p : f.problems) problems += (problems.empty() ? "" : "; ") + p;
    if (f.logs.empty()) {
      csv += fmt::format("{},{},{},{},,,,,,{}\n", q(f.plant), q(f.controller), f.kind,
                         q(f.model_file), q(problems));
      continue;
    }
    for (std::size_t i = 0; i < f.logs.size(); ++i) {
      const ExcitationRecord& x = f.records[i];
      csv += fmt::format("{},{},{},{},{},{},{},{},{:g},{}\n", q(f.plant), q(f.controller), f.kind,
                         q(f.model_file), q(f.logs[i]), q(x.plant_name), q(x.kind), x.seed,
                         x.duration_s, q(problems));
    }
  }
  return csv;
}

}  // namespace softmpc
