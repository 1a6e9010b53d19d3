#include "experiments/config_reader.h"

#include <fmt/core.h>

#include <cmath>
#include <filesystem>

namespace softmpc {

void ConfigReader::Fail(const std::string& path, const std::string& why) const {
  throw ConfigError(file_, path, why);
}

std::string ConfigReader::Join(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

std::string ConfigReader::Index(const std::string& path, std::size_t i) {
  return fmt::format("{}[{}]", path, i);
}

void ConfigReader::CheckKeys(const nlohmann::json& node, const std::string& path,
                             const std::set<std::string>& allowed) const {
  if (!node.is_object()) Fail(path, "expected a mapping");
  for (const auto& [key, value] : node.items()) {
    if (!allowed.count(key)) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      Fail(Join(path, key), "unknown key (allowed: " + list + ")");
    }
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

double ConfigReader::Positive(const nlohmann::json& node, const std::string& path) const {
  const double v = Number(node, path);
  if (!(v > 0)) Fail(path, fmt::format("must be > 0, got {}", v));
  return v;
}

double ConfigReader::NonNegative(const nlohmann::json& node, const std::string& path) const {
  const double v = Number(node, path);
  if (!(v >= 0)) Fail(path, fmt::format("must be >= 0, got {}", v));
  return v;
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
  if (!node.is_array() || node.size() != 3) {
    Fail(path, fmt::format("expected a list of 3 numbers [x, y, z], got {}", node.dump()));
  }
  Eigen::Vector3d v;
  for (std::size_t i = 0; i < 3; ++i) v[i] = Number(node[i], Index(path, i));
  return v;
}

std::string ConfigReader::Choice(const nlohmann::json& node, const std::string& path,
                                 const std::set<std::string>& choices) const {
  const std::string s = String(node, path);
  if (!choices.count(s)) {
    std::string list;
    for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
    Fail(path, fmt::format("unknown value '{}' (expected one of: {})", s, list));
  }
  return s;
}

}  // namespace softmpc
