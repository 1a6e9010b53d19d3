// ConfigReader: the JSON type tests; every other check and message is the core's.
#include "experiments/config_reader.h"

#include <fmt/core.h>

#include <cmath>

namespace softmpc {

void ConfigReader::Fail(const std::string& path, const std::string& why) const {
  throw ConfigError(file_, path, why);
}

void ConfigReader::CheckKeys(const nlohmann::json& node, const std::string& path,
                             const std::set<std::string>& allowed) const {
  if (!node.is_object()) Fail(path, "expected a mapping");
  for (const auto& [key, value] : node.items()) {
    if (!allowed.count(key)) Fail(Join(path, key), UnknownKeyMessage(allowed));
  }
}

bool ConfigReader::Has(const nlohmann::json& map, const std::string& key) const {
  return map.is_object() && map.contains(key) && !map.at(key).is_null();
}

const nlohmann::json& ConfigReader::Require(const nlohmann::json& map, const std::string& path,
                                            const std::string& key) const {
  if (!Has(map, key)) Fail(Join(path, key), "missing required key");
  return map.at(key);
}

double ConfigReader::Number(const nlohmann::json& node, const std::string& path) const {
  if (!node.is_number()) Fail(path, fmt::format("expected a number, got {}", node.dump()));
  const double v = node.get<double>();
  if (!std::isfinite(v)) Fail(path, "expected a finite number");
  return v;
}

double ConfigReader::Number(const nlohmann::json& node, const std::string& path,
                            const Bounds& bounds) const {
  const double v = Number(node, path);
  if (!bounds.Contains(v)) Fail(path, bounds.Refusal(v));
  return v;
}

double ConfigReader::Positive(const nlohmann::json& node, const std::string& path) const {
  return Number(node, path, softmpc::Positive());
}

double ConfigReader::NonNegative(const nlohmann::json& node, const std::string& path) const {
  return Number(node, path, softmpc::NonNegative());
}

std::int64_t ConfigReader::Integer(const nlohmann::json& node, const std::string& path) const {
  if (!node.is_number_integer())
    Fail(path, fmt::format("expected an integer, got {}", node.dump()));
  return node.get<std::int64_t>();
}

std::string ConfigReader::String(const nlohmann::json& node, const std::string& path) const {
  if (!node.is_string()) Fail(path, fmt::format("expected a string, got {}", node.dump()));
  return node.get<std::string>();
}

bool ConfigReader::Bool(const nlohmann::json& node, const std::string& path) const {
  if (!node.is_boolean()) Fail(path, fmt::format("expected true or false, got {}", node.dump()));
  return node.get<bool>();
}

Eigen::Vector3d ConfigReader::Vector3(const nlohmann::json& node, const std::string& path) const {
  if (!node.is_array() || node.size() != 3) Fail(path, Vector3Message(node.dump()));
  Eigen::Vector3d v;
  for (std::size_t i = 0; i < 3; ++i) v[i] = Number(node[i], Index(path, i));
  return v;
}

std::string ConfigReader::Choice(const nlohmann::json& node, const std::string& path,
                                 const std::set<std::string>& choices) const {
  const std::string s = String(node, path);
  if (!choices.count(s)) Fail(path, UnknownValueMessage(s, {choices.begin(), choices.end()}));
  return s;
}

}  // namespace softmpc
