// Suites: LoadSuite (scenarios, controllers, plants and their arms, seeds, sweep, overrides)
// and ExpandSuite, every combination as a validated run with its id; SweepLabel,
// IsValidRunId, SingleRun and ShardOf.
#include <fmt/core.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "common/json_reader.h"
#include "experiments/scenario.h"
#include "experiments/scenario_internal.h"

namespace softmpc {

namespace fs = std::filesystem;
using nlohmann::json;
using scenario_internal::CheckName;
using scenario_internal::CheckSettableKey;
using scenario_internal::kScenarioKeys;
using scenario_internal::NotFound;
using scenario_internal::ResolvePath;
using scenario_internal::SetDottedKey;

SuiteSpec LoadSuite(const std::string& file, const PathResolver& resolve) {
  const json doc = LoadYamlFileAsJson(file);
  const JsonReader r(file);
  r.CheckKeys(doc, "", {"name", "scenarios", "controllers", "plants", "seeds", "overrides", "sweep"});
  SuiteSpec s;
  s.source = file;
  s.name = r.Has(doc, "name") ? r.String(doc.at("name"), "name") : fs::path(file).stem().string();
  CheckName(r, s.name, "name");
  const json& scenarios = r.Require(doc, "", "scenarios");
  if (!scenarios.is_array() || scenarios.empty())
    r.Fail("scenarios", "expected a non-empty list of scenario files");
  for (std::size_t i = 0; i < scenarios.size(); ++i) {
    const std::string given = r.String(scenarios[i], r.Index("scenarios", i));
    const std::string resolved = ResolvePath(given, file, resolve);
    std::error_code ec;
    if (!fs::is_regular_file(resolved, ec))
      r.Fail(r.Index("scenarios", i), NotFound("scenario file", given, file));
    s.scenario_files.push_back(resolved);
  }
  auto list = [&](const std::string& key, std::vector<json>* out) {
    if (!r.Has(doc, key)) return;
    const json& l = doc.at(key);
    if (!l.is_array() || l.empty()) r.Fail(key, "expected a non-empty list");
    for (std::size_t i = 0; i < l.size(); ++i) {
      json item = l[i].is_string() ? json{{"type", l[i]}} : l[i];
      if (!item.is_object()) r.Fail(r.Index(key, i), "expected a type name or a mapping");
      out->push_back(item);
    }
  };
  list("controllers", &s.controllers);
  list("plants", &s.plants);
  // A controller entry's `per_scenario`: {scenario name: {dotted key of the entry: value}}, the
  // settings one scenario's runs of that controller get on top of the entry's (e.g. what the lab
  // set its controller to on each recorded run); `per_plant` likewise per plant name (e.g. a
  // learned model fitted on that plant), applied after per_scenario. Names are checked by
  // ExpandSuite.
  for (std::size_t i = 0; i < s.controllers.size(); ++i) {
    const json& c = s.controllers[i];
    for (const char* per : {"per_scenario", "per_plant"}) {
      if (!c.contains(per)) continue;
      const std::string what = std::string(per) == "per_scenario" ? "scenario" : "plant";
      const std::string key = r.Index("controllers", i) + "." + per;
      const json& m = c[per];
      if (!m.is_object() || m.empty())
        r.Fail(key, "expected a mapping of " + what + " names to {dotted key: value} mappings");
      for (const auto& [name, sets] : m.items()) {
        const std::string skey = r.Join(key, name);
        if (!sets.is_object() || sets.empty())
          r.Fail(skey, "expected a mapping of dotted keys of the controller entry to values");
        for (const auto& [path, value] : sets.items()) {
          (void)value;
          const std::string top = path.substr(0, path.find('.'));
          if (path.empty() || path.back() == '.' || path.find("..") != std::string::npos ||
              !(top == "options" || top == "rate_hz"))
            r.Fail(r.Join(skey, path),
                   "expected a dotted key of the controller entry: options.<key> (e.g. "
                   "options.constraints.du_max_pa) or rate_hz");
        }
      }
    }
  }
  // A plant entry's `arm` replaces the scenario's arm file for that plant's runs, the
  // controller's model included: a world with a different arm (e.g. ideal valves), not a
  // plant that differs from the model (that is plant.options.mismatch.arm_file).
  for (std::size_t i = 0; i < s.plants.size(); ++i) {
    json& p = s.plants[i];
    if (!p.contains("arm")) continue;
    const std::string key = r.Index("plants", i) + ".arm";
    if (!p["arm"].is_string() || p["arm"].get<std::string>().empty())
      r.Fail(key, "expected the path of an arm file");
    const std::string given = p["arm"].get<std::string>();
    const std::string resolved = ResolvePath(given, file, resolve);
    std::error_code ec;
    if (!fs::is_regular_file(resolved, ec)) r.Fail(key, NotFound("arm file", given, file));
    p["arm"] = resolved;
  }
  if (r.Has(doc, "seeds")) {
    const json& seeds = doc.at("seeds");
    if (!seeds.is_array() || seeds.empty())
      r.Fail("seeds", "expected a non-empty list of integers");
    for (std::size_t i = 0; i < seeds.size(); ++i) {
      const std::int64_t v = r.Integer(seeds[i], r.Index("seeds", i));
      if (v < 0) r.Fail(r.Index("seeds", i), "must be >= 0");
      s.seeds.push_back(static_cast<std::uint64_t>(v));
    }
  }
  if (r.Has(doc, "sweep")) {
    const json& w = doc.at("sweep");
    r.CheckKeys(w, "sweep", {"name", "values", "set"});
    s.sweep_name = r.String(r.Require(w, "sweep", "name"), "sweep.name");
    CheckName(r, s.sweep_name, "sweep.name");
    const json& values = r.Require(w, "sweep", "values");
    if (!values.is_array() || values.empty())
      r.Fail("sweep.values", "expected a non-empty list of numbers");
    for (std::size_t i = 0; i < values.size(); ++i) {
      const double v = r.Number(values[i], r.Index("sweep.values", i));
      if (std::find(s.sweep_values.begin(), s.sweep_values.end(), v) != s.sweep_values.end())
        r.Fail(r.Index("sweep.values", i), fmt::format("{:g} appears twice", v));
      s.sweep_values.push_back(v);
    }
    const json& set = r.Require(w, "sweep", "set");
    if (!set.is_object() || set.empty())
      r.Fail("sweep.set", "expected a mapping of scenario keys to one value per sweep value");
    for (const auto& [path, entry] : set.items()) {
      const std::string key = r.Join("sweep.set", path);
      CheckSettableKey(r, path, key, {"name", "sweep", "seed"}, "a sweep");
      SuiteSpec::SweepKey k{path, {}, {}};
      json list = entry;
      std::string list_key = key;
      if (entry.is_object()) {  // {values: [...], controllers: [types]}
        r.CheckKeys(entry, key, {"values", "controllers"});
        list = r.Require(entry, key, "values");
        list_key = r.Join(key, "values");
        const json& only = r.Require(entry, key, "controllers");
        const std::string only_key = r.Join(key, "controllers");
        if (!only.is_array() || only.empty())
          r.Fail(only_key, "expected a non-empty list of controller types");
        for (std::size_t i = 0; i < only.size(); ++i)
          k.controllers.push_back(r.String(only[i], r.Index(only_key, i)));
      }
      if (!list.is_array() || list.size() != s.sweep_values.size())
        r.Fail(list_key, fmt::format("expected a list of {} values, one per sweep value",
                                     s.sweep_values.size()));
      k.values.assign(list.begin(), list.end());
      s.sweep_set.push_back(std::move(k));
    }
  }
  if (r.Has(doc, "overrides")) {
    s.overrides = doc.at("overrides");
    r.CheckKeys(s.overrides, "overrides", kScenarioKeys);
    for (const char* k : {"name", "plant", "controller"}) {
      if (s.overrides.contains(k)) {
        r.Fail(r.Join("overrides", k),
               "set plants/controllers in the suite's own lists, not in overrides");
      }
    }
  }
  return s;
}

namespace {

// A plant entry's name: its `name`, else its type (as ParseScenario names it); "" if neither.
std::string PlantEntryName(const json& p) {
  if (!p.is_object()) return "";
  if (p.contains("name") && p["name"].is_string()) return p["name"].get<std::string>();
  if (p.contains("type") && p["type"].is_string()) return p["type"].get<std::string>();
  return "";
}

// The scenario document of one suite combination: the scenario with the suite's controller and
// plant entries (null: the scenario's own; rate_hz and step_s default to the scenario's, a plant
// entry's arm replaces the scenario's), the seed, and sweep value vi's keys and label.
json CombinationDocument(const json& base, const json& controller, const json& plant,
                         std::uint64_t seed, const SuiteSpec& suite, std::size_t vi,
                         const JsonReader& r) {
  json doc = base;
  if (!controller.is_null()) {
    json c = controller;
    json per_scenario, per_plant;
    if (c.contains("per_scenario")) {
      per_scenario = c["per_scenario"];
      c.erase("per_scenario");
    }
    if (c.contains("per_plant")) {
      per_plant = c["per_plant"];
      c.erase("per_plant");
    }
    if (!c.contains("rate_hz") && base.contains("controller") &&
        base["controller"].contains("rate_hz")) {
      c["rate_hz"] = base["controller"]["rate_hz"];
    }
    const std::string name = base.contains("name") && base["name"].is_string()
                                 ? base["name"].get<std::string>()
                                 : std::string();
    if (per_scenario.is_object() && per_scenario.contains(name)) {
      for (const auto& [path, value] : per_scenario[name].items())
        SetDottedKey(&c, path, value, r, "per_scenario." + name + "." + path);
    }
    if (per_plant.is_object()) {
      const json& p = plant.is_null() ? (base.contains("plant") ? base["plant"] : json()) : plant;
      const std::string plant_name = PlantEntryName(p);
      if (per_plant.contains(plant_name))
        for (const auto& [path, value] : per_plant[plant_name].items())
          SetDottedKey(&c, path, value, r, "per_plant." + plant_name + "." + path);
    }
    doc["controller"] = c;
  }
  if (!plant.is_null()) {
    json p = plant;
    if (p.contains("arm")) {  // resolved by ParseSuite
      doc["arm"] = p["arm"];
      p.erase("arm");
    }
    if (!p.contains("step_s") && base.contains("plant") && base["plant"].contains("step_s")) {
      p["step_s"] = base["plant"]["step_s"];
    }
    doc["plant"] = p;
  }
  doc["seed"] = seed;
  if (!suite.sweep_name.empty()) {
    const std::string type = doc.contains("controller") && doc["controller"].contains("type") &&
                                     doc["controller"]["type"].is_string()
                                 ? doc["controller"]["type"].get<std::string>()
                                 : std::string();
    for (const auto& k : suite.sweep_set) {
      if (!k.controllers.empty() &&
          std::find(k.controllers.begin(), k.controllers.end(), type) == k.controllers.end())
        continue;
      SetDottedKey(&doc, k.path, k.values[vi], r, "sweep.set." + k.path);
    }
    doc["sweep"] = {{"name", suite.sweep_name}, {"value", suite.sweep_values[vi]}};
  }
  ApplyScenarioOverrides(&doc, suite.run_overrides);
  return doc;
}

// Parses a combination's document; errors in a suite's controller/plant entries name the suite
// file and the entry, others the scenario file.
Scenario ParseCombination(const json& doc, const std::string& file, const PathResolver& resolve,
                          const SuiteSpec& suite, const json& controller, std::size_t ci,
                          const json& plant, std::size_t pi) {
  try {
    return ParseScenario(doc, file, resolve);
  } catch (const ConfigError& e) {
    const ConfigError named = ErrorForOverrides(e, suite.run_overrides);
    if (named.file() != e.file()) throw named;  // about a key the command line set
    if (e.key().rfind("controller", 0) == 0 && !controller.is_null()) {
      throw ConfigError(suite.source, JsonReader::Index("controllers", ci) + e.key().substr(10),
                        e.why());
    }
    if (e.key().rfind("plant", 0) == 0 && !plant.is_null()) {
      throw ConfigError(suite.source, JsonReader::Index("plants", pi) + e.key().substr(5), e.why());
    }
    throw;
  }
}

std::string RunId(const Scenario& sc) {
  std::string id = fmt::format("{}__{}__{}__", sc.name, sc.controller.name, sc.plant.name);
  if (!sc.sweep_name.empty()) id += SweepLabel(sc.sweep_name, sc.sweep_value) + "__";
  return id + fmt::format("s{}", sc.seed);
}

}  // namespace

std::string SweepLabel(const std::string& name, double value) {
  std::string v = fmt::format("{:g}", value);
  v.erase(std::remove(v.begin(), v.end(), '+'), v.end());
  return name + v;
}

std::vector<RunSpec> ExpandSuite(
    const SuiteSpec& suite, const PathResolver& resolve,
    const std::function<void(std::size_t done, std::size_t total)>& progress) {
  std::vector<RunSpec> runs;
  const std::size_t total =
      suite.scenario_files.size() * std::max<std::size_t>(1, suite.controllers.size()) *
      std::max<std::size_t>(1, suite.plants.size()) *
      std::max<std::size_t>(1, suite.sweep_values.size()) *
      std::max<std::size_t>(1, suite.seeds.size());
  runs.reserve(total);
  std::map<std::string, std::string> seen;  // id -> where it came from
  const JsonReader suite_reader(suite.source);
  for (const auto& file : suite.scenario_files) {
    json base = LoadYamlFileAsJson(file);
    if (!base.is_object()) throw ConfigError(file, "", "expected a mapping");
    // Relative paths inside the scenario stay relative to the scenario file.
    if (base.contains("arm") && base["arm"].is_string()) {
      base["arm"] = ResolvePath(base["arm"].get<std::string>(), file, resolve);
    }
    for (const auto& [k, v] : suite.overrides.items()) base[k] = v;
    if (!base.contains("name")) base["name"] = fs::path(file).stem().string();
    // Validate the scenario as written (with overrides) first: errors name the scenario file,
    // or the command-line override they are about.
    Scenario plain;
    try {
      json with_run_overrides = base;
      ApplyScenarioOverrides(&with_run_overrides, suite.run_overrides);
      plain = ParseScenario(with_run_overrides, file, resolve);
    } catch (const ConfigError& e) {
      throw ErrorForOverrides(e, suite.run_overrides);
    }
    std::vector<json> controllers = suite.controllers;
    std::vector<json> plants = suite.plants;
    if (controllers.empty()) controllers.push_back(nullptr);
    if (plants.empty()) plants.push_back(nullptr);
    std::vector<std::uint64_t> seeds = suite.seeds;
    if (seeds.empty()) seeds.push_back(plain.seed);
    for (std::size_t ci = 0; ci < controllers.size(); ++ci) {
      for (std::size_t pi = 0; pi < plants.size(); ++pi) {
        const std::size_t num_values = std::max<std::size_t>(1, suite.sweep_values.size());
        for (std::size_t vi = 0; vi < num_values; ++vi) {
          for (std::uint64_t seed : seeds) {
            const json doc =
                CombinationDocument(base, controllers[ci], plants[pi], seed, suite, vi, suite_reader);
            Scenario sc = ParseCombination(doc, file, resolve, suite, controllers[ci], ci,
                                           plants[pi], pi);
            RunSpec run;
            run.index = static_cast<int>(runs.size());
            run.id = RunId(sc);
            const std::string where = fmt::format("{} (controller {}, plant {})", file, ci, pi);
            if (!IsValidRunId(run.id))
              suite_reader.Fail("", fmt::format("run id '{}' ({}) is not valid", run.id, where));
            if (auto it = seen.find(run.id); it != seen.end()) {
              suite_reader.Fail(
                  "", fmt::format("two runs share the id '{}' ({} and {}); give them distinct names",
                                  run.id, it->second, where));
            }
            seen[run.id] = where;
            run.scenario = std::move(sc);
            runs.push_back(std::move(run));
            if (progress && runs.size() % 10000 == 0) progress(runs.size(), total);
          }
        }
      }
    }
  }
  // Every scenario a controller's per_scenario names must be one of the suite's.
  std::set<std::string> names;
  for (const auto& run : runs) names.insert(run.scenario.name);
  for (std::size_t ci = 0; ci < suite.controllers.size(); ++ci) {
    const json& c = suite.controllers[ci];
    if (!c.contains("per_scenario")) continue;
    for (const auto& [scenario, sets] : c["per_scenario"].items()) {
      (void)sets;
      if (!names.count(scenario)) {
        std::string list;
        for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
        suite_reader.Fail(JsonReader::Index("controllers", ci) + ".per_scenario." + scenario,
                          fmt::format("no scenario of the suite is named '{}' (they are: {})",
                                      scenario, list));
      }
    }
  }
  // Every plant a controller's per_plant names must be one of the suite's.
  std::set<std::string> plant_names;
  for (const auto& run : runs) plant_names.insert(run.scenario.plant.name);
  for (std::size_t ci = 0; ci < suite.controllers.size(); ++ci) {
    const json& c = suite.controllers[ci];
    if (!c.contains("per_plant")) continue;
    for (const auto& [plant, sets] : c["per_plant"].items()) {
      (void)sets;
      if (!plant_names.count(plant)) {
        std::string list;
        for (const auto& n : plant_names) list += (list.empty() ? "" : ", ") + n;
        suite_reader.Fail(JsonReader::Index("controllers", ci) + ".per_plant." + plant,
                          fmt::format("no plant of the suite is named '{}' (they are: {})", plant,
                                      list));
      }
    }
  }
  return runs;
}

bool IsValidRunId(const std::string& id) {
  if (id.empty() || id.size() > 200 || id[0] == '.') return false;
  if (id.find("..") != std::string::npos) return false;
  for (char c : id) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.'))
      return false;
  }
  return true;
}

std::vector<RunSpec> SingleRun(const Scenario& scenario) {
  RunSpec run;
  run.index = 0;
  run.id = fmt::format("{}__{}__{}__s{}", scenario.name, scenario.controller.name,
                       scenario.plant.name, scenario.seed);
  if (!IsValidRunId(run.id))
    throw ConfigError(scenario.source, "name", fmt::format("run id '{}' is not valid", run.id));
  run.scenario = scenario;
  return {run};
}

std::vector<RunSpec> ShardOf(const std::vector<RunSpec>& runs, int k, int n) {
  std::vector<RunSpec> out;
  for (const auto& run : runs) {
    if (run.index % n == k - 1) out.push_back(run);
  }
  return out;
}

}  // namespace softmpc
