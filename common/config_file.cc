// YAML files: LoadYamlFile with its duplicate-key check, and YAML <-> JSON.
#include "common/config_file.h"

#include <fmt/core.h>
#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <system_error>

#include "common/config_error.h"

namespace softmpc {

namespace {

void RejectDuplicates(const YAML::Node& node, const std::string& file, const std::string& path) {
  if (node.IsMap()) {
    std::map<std::string, YAML::Mark> seen;
    for (const auto& kv : node) {
      const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : std::string("<complex key>");
      const std::string child = JoinKey(path, key);
      const YAML::Mark m = kv.first.Mark();
      if (auto it = seen.find(key); it != seen.end()) {
        throw ConfigError(file, child,
                          "duplicate key (line " + std::to_string(m.line + 1) + ", column " +
                              std::to_string(m.column + 1) + "; first at line " +
                              std::to_string(it->second.line + 1) + ")");
      }
      seen.emplace(key, m);
      RejectDuplicates(kv.second, file, child);
    }
  } else if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) RejectDuplicates(node[i], file, IndexKey(path, i));
  }
}

}  // namespace

void RejectDuplicateYamlKeys(const YAML::Node& node, const std::string& file) {
  RejectDuplicates(node, file, "");
}

YAML::Node LoadYamlFile(const std::filesystem::path& file) {
  const std::string f = file.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) throw ConfigError(f, "", "file not found");
  YAML::Node root;
  try {
    root = YAML::LoadFile(f);
  } catch (const YAML::BadFile&) {
    throw ConfigError(f, "", "cannot open file");
  } catch (const YAML::Exception& e) {
    throw ConfigError(f, "",
                      "YAML syntax error at line " + std::to_string(e.mark.line + 1) +
                          ", column " + std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
  RejectDuplicateYamlKeys(root, f);
  return root;
}

nlohmann::json YamlToJson(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Null:
    case YAML::NodeType::Undefined:
      return nullptr;
    case YAML::NodeType::Sequence: {
      nlohmann::json a = nlohmann::json::array();
      for (const auto& item : node) a.push_back(YamlToJson(item));
      return a;
    }
    case YAML::NodeType::Map: {
      nlohmann::json o = nlohmann::json::object();
      for (const auto& kv : node) o[kv.first.as<std::string>()] = YamlToJson(kv.second);
      return o;
    }
    case YAML::NodeType::Scalar: {
      const std::string& s = node.Scalar();
      if (node.Tag() == "!") return s;  // quoted in the source
      std::int64_t i = 0;
      if (YAML::convert<std::int64_t>::decode(node, i)) return i;
      double d = 0;
      if (YAML::convert<double>::decode(node, d)) return d;
      if (s == "true" || s == "True" || s == "TRUE") return true;
      if (s == "false" || s == "False" || s == "FALSE") return false;
      return s;
    }
  }
  return nullptr;
}

YAML::Node JsonToYaml(const nlohmann::json& json) {
  if (json.is_object()) {
    YAML::Node n(YAML::NodeType::Map);
    for (const auto& [k, v] : json.items()) n[k] = JsonToYaml(v);
    return n;
  }
  if (json.is_array()) {
    YAML::Node n(YAML::NodeType::Sequence);
    for (const auto& v : json) n.push_back(JsonToYaml(v));
    return n;
  }
  if (json.is_boolean()) return YAML::Node(json.get<bool>());
  if (json.is_number_integer()) return YAML::Node(json.get<std::int64_t>());
  if (json.is_number()) return YAML::Node(fmt::format("{}", json.get<double>()));
  if (json.is_string()) {
    YAML::Node n(json.get<std::string>());
    n.SetTag("!");  // a string, even if it looks like a number
    return n;
  }
  return YAML::Node(YAML::NodeType::Null);
}

nlohmann::json LoadYamlFileAsJson(const std::string& file) {
  return YamlToJson(LoadYamlFile(file));
}

}  // namespace softmpc
