// Dotted scenario keys and the command line's overrides: CheckSettableKey and SetDottedKey
// (shared with a suite's sweep), ParseSetOverride, ApplyScenarioOverrides, ErrorForOverrides
// and LoadScenario with overrides.
#include <fmt/core.h>

#include <set>
#include <string>
#include <utility>

#include "common/json_reader.h"
#include "experiments/scenario.h"
#include "experiments/scenario_internal.h"

namespace softmpc {

using nlohmann::json;
using scenario_internal::CheckSettableKey;
using scenario_internal::SetDottedKey;

namespace scenario_internal {

// A dotted scenario key a suite's sweep or a command-line override may set: "a.b.c", its first
// part a scenario key other than `refused`; else a ConfigError at `key`.
void CheckSettableKey(const JsonReader& r, const std::string& path, const std::string& key,
                      const std::set<std::string>& refused, const std::string& who) {
  if (path.empty() || path.front() == '.' || path.back() == '.' ||
      path.find("..") != std::string::npos)
    r.Fail(key, "expected a dotted scenario key such as controller.rate_hz");
  const std::string top = path.substr(0, path.find('.'));
  if (!kScenarioKeys.count(top) || refused.count(top)) {
    std::string list;
    for (const auto& k : kScenarioKeys)
      if (!refused.count(k)) list += (list.empty() ? "" : ", ") + k;
    r.Fail(key, fmt::format("'{}' is not a scenario key {} can set (those are: {})", top, who, list));
  }
}

// Sets doc[a][b]...[z] = value for the path "a.b...z", creating mappings on the way; a
// non-mapping on the way is an error at `key` of the suite.
void SetDottedKey(json* doc, const std::string& path, const json& value, const JsonReader& r,
                  const std::string& key) {
  json* node = doc;
  std::size_t start = 0;
  for (;;) {
    const std::size_t dot = path.find('.', start);
    const std::string part = path.substr(start, dot == std::string::npos ? dot : dot - start);
    if (!node->is_object()) r.Fail(key, fmt::format("'{}' is not a mapping in the scenario", part));
    if (dot == std::string::npos) {
      (*node)[part] = value;
      return;
    }
    node = &(*node)[part];
    if (node->is_null()) *node = json::object();
    start = dot + 1;
  }
}

}  // namespace scenario_internal

namespace {

// A replacement `plant` or `controller` mapping keeps the document's step_s or rate_hz unless it
// gives its own, as a suite's plant and controller entries do.
json WithDocumentRate(const json& doc, const std::string& section, const char* key, json value) {
  if (value.is_object() && !value.contains(key) && doc.contains(section) &&
      doc[section].is_object() && doc[section].contains(key))
    value[key] = doc[section][key];
  return value;
}

// The key path of a ConfigError with the component factories' "FILE (plant.options)" source
// folded back into it, and the file.
std::pair<std::string, std::string> FullKey(const ConfigError& e) {
  for (const char* section : {"plant.options", "controller.options", "estimator.options"}) {
    const std::string suffix = fmt::format(" ({})", section);
    const std::string& f = e.file();
    if (f.size() > suffix.size() && f.compare(f.size() - suffix.size(), suffix.size(), suffix) == 0)
      return {f.substr(0, f.size() - suffix.size()),
              e.key().empty() ? section : fmt::format("{}.{}", section, e.key())};
  }
  return {e.file(), e.key()};
}

bool StartsWith(const std::string& s, const std::string& prefix) {
  return s.size() > prefix.size() && s.compare(0, prefix.size(), prefix) == 0;
}

}  // namespace

ScenarioOverride ParseSetOverride(const std::string& text, const std::string& option) {
  const JsonReader r(option);
  if (const std::size_t bad = InvalidUtf8At(text); bad != std::string::npos)
    r.Fail("", fmt::format("'{}?...': byte {} (0x{:02X}) is not UTF-8; softmpc reads its "
                           "options and files as UTF-8",
                           text.substr(0, bad), bad + 1, static_cast<unsigned char>(text[bad])));
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos)
    r.Fail("", fmt::format("'{}': expected KEY=VALUE, e.g. controller.options.horizon=15", text));
  ScenarioOverride o;
  o.path = text.substr(0, eq);
  o.option = fmt::format("{} {}", option, text);
  const JsonReader named(o.option);
  CheckSettableKey(named, o.path, o.path, {"sweep", "seed"}, option);
  const std::string value = text.substr(eq + 1);
  YAML::Node node;
  try {
    node = YAML::Load(value);
  } catch (const YAML::Exception& e) {
    named.Fail(o.path, fmt::format("the value '{}' is not YAML: {}", value, e.msg));
  }
  RejectDuplicateYamlKeys(node, o.option);
  o.value = YamlToJson(node);
  if (o.value.is_null())
    named.Fail(o.path, "no value after '=' (a key cannot be removed, only set)");
  return o;
}

void ApplyScenarioOverrides(json* doc, const std::vector<ScenarioOverride>& overrides) {
  for (const auto& o : overrides) {
    json value = o.value;
    if (o.path == "plant") value = WithDocumentRate(*doc, "plant", "step_s", value);
    if (o.path == "controller") value = WithDocumentRate(*doc, "controller", "rate_hz", value);
    SetDottedKey(doc, o.path, value, JsonReader(o.option), o.path);
  }
}

ConfigError ErrorForOverrides(const ConfigError& error,
                              const std::vector<ScenarioOverride>& overrides) {
  const auto [file, key] = FullKey(error);
  for (auto o = overrides.rbegin(); o != overrides.rend(); ++o) {  // the last one set it
    if (key == o->path || StartsWith(key, o->path + ".") || StartsWith(key, o->path + "[") ||
        StartsWith(o->path, key + ".") || (key.empty() && error.file() == o->option)) {
      if (error.file() == o->option) return error;  // already names it
      return ConfigError(fmt::format("{} (on {})", o->option, file), key, error.why());
    }
  }
  if (overrides.empty() || error.file() != file) return error;
  // Not about an overridden key, but maybe because of one (e.g. a --duration shorter than the
  // file's metrics.skip_s): say which were applied.
  std::string applied;
  for (const auto& o : overrides) applied += (applied.empty() ? "" : ", ") + o.option;
  return ConfigError(error.file(), error.key(), fmt::format("{} (with {})", error.why(), applied));
}

Scenario LoadScenario(const std::string& file, const PathResolver& resolve,
                      const std::vector<ScenarioOverride>& overrides) {
  json doc = LoadYamlFileAsJson(file);
  if (!doc.is_object()) throw ConfigError(file, "", "expected a mapping");
  try {
    ApplyScenarioOverrides(&doc, overrides);
    return ParseScenario(doc, file, resolve);
  } catch (const ConfigError& e) {
    throw ErrorForOverrides(e, overrides);
  }
}

}  // namespace softmpc
