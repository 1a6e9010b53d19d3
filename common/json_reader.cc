// JsonReader: the JSON type tests; the refusals are the same texts as StrictReader's.
#include "common/json_reader.h"

#include <cmath>

namespace softmpc {

void JsonReader::Fail(const std::string& path, const std::string& why) const {
  throw ConfigError(file_, path, why);
}

void JsonReader::CheckKeys(const nlohmann::json& node, const std::string& path,
                           const std::set<std::string>& allowed) const {
  if (!node.is_object()) Fail(path, "expected a mapping");
  for (const auto& [key, value] : node.items()) {
    if (!allowed.count(key)) Fail(Join(path, key), UnknownKeyMessage(key, allowed));
  }
}

bool JsonReader::Has(const nlohmann::json& map, const std::string& key) const {
  return map.is_object() && map.contains(key) && !map.at(key).is_null();
}

const nlohmann::json& JsonReader::Require(const nlohmann::json& map, const std::string& path,
                                          const std::string& key) const {
  if (!Has(map, key)) Fail(Join(path, key), "missing required key");
  return map.at(key);
}

double JsonReader::Number(const nlohmann::json& node, const std::string& path) const {
  if (!node.is_number()) Fail(path, TypeRefusal("a number", node.dump()));
  const double v = node.get<double>();
  if (!std::isfinite(v)) Fail(path, TypeRefusal("a finite number", ""));
  return v;
}

double JsonReader::Number(const nlohmann::json& node, const std::string& path,
                          const Bounds& bounds) const {
  const double v = Number(node, path);
  if (!bounds.Contains(v)) Fail(path, bounds.Refusal(v));
  return v;
}

double JsonReader::Positive(const nlohmann::json& node, const std::string& path) const {
  return Number(node, path, softmpc::Positive());
}

double JsonReader::NonNegative(const nlohmann::json& node, const std::string& path) const {
  return Number(node, path, softmpc::NonNegative());
}

std::int64_t JsonReader::Integer(const nlohmann::json& node, const std::string& path) const {
  if (!node.is_number_integer()) Fail(path, TypeRefusal("an integer", node.dump()));
  return node.get<std::int64_t>();
}

std::string JsonReader::String(const nlohmann::json& node, const std::string& path) const {
  if (!node.is_string()) Fail(path, TypeRefusal("a string", node.dump()));
  return node.get<std::string>();
}

bool JsonReader::Bool(const nlohmann::json& node, const std::string& path) const {
  if (!node.is_boolean()) Fail(path, TypeRefusal("true or false", node.dump()));
  return node.get<bool>();
}

Eigen::Vector3d JsonReader::Vector3(const nlohmann::json& node, const std::string& path) const {
  if (!node.is_array() || node.size() != 3) Fail(path, Vector3Message(node.dump()));
  Eigen::Vector3d v;
  for (std::size_t i = 0; i < 3; ++i) v[i] = Number(node[i], Index(path, i));
  return v;
}

std::string JsonReader::Choice(const nlohmann::json& node, const std::string& path,
                               const std::set<std::string>& choices) const {
  const std::string s = String(node, path);
  if (!choices.count(s)) Fail(path, UnknownValueMessage(s, {choices.begin(), choices.end()}));
  return s;
}

}  // namespace softmpc
