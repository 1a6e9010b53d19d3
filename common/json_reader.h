// Strict reading of scenario and suite documents. Files are YAML; they are read into JSON
// (so suites can merge overrides and run metadata can record the resolved document), then
// every key is checked against the keys the schema allows and every value against its type
// and range. Every error is a ConfigError naming the file, the dotted key path (e.g.
// `reference.radius_m`, `obstacles[1].centre_m`) and the problem.
//
// JsonReader is the configuration reader's face for JSON documents (StrictReader,
// common/strict_reader.h, is its face for YAML mappings): key paths, bounds and every refusal
// text (unknown key, unknown value, wrong type, [x, y, z]) are the shared ones; only the JSON
// type tests are here.
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "common/config_error.h"
#include "common/config_file.h"  // YamlToJson, JsonToYaml, LoadYamlFileAsJson
#include "common/strict_reader.h"

namespace softmpc {

class JsonReader {
 public:
  explicit JsonReader(std::string file) : file_(std::move(file)) {}
  const std::string& file() const { return file_; }

  [[noreturn]] void Fail(const std::string& path, const std::string& why) const;

  /// `node` must be a mapping whose keys are all in `allowed`.
  void CheckKeys(const nlohmann::json& node, const std::string& path,
                 const std::set<std::string>& allowed) const;
  const nlohmann::json& Require(const nlohmann::json& map, const std::string& path,
                                const std::string& key) const;
  bool Has(const nlohmann::json& map, const std::string& key) const;

  double Number(const nlohmann::json& node, const std::string& path) const;
  /// A number inside `bounds` (the core's Bounds and refusal message).
  double Number(const nlohmann::json& node, const std::string& path, const Bounds& bounds) const;
  double Positive(const nlohmann::json& node, const std::string& path) const;
  double NonNegative(const nlohmann::json& node, const std::string& path) const;
  std::int64_t Integer(const nlohmann::json& node, const std::string& path) const;
  std::string String(const nlohmann::json& node, const std::string& path) const;
  bool Bool(const nlohmann::json& node, const std::string& path) const;
  Eigen::Vector3d Vector3(const nlohmann::json& node, const std::string& path) const;
  /// One of `choices` (the message lists them).
  std::string Choice(const nlohmann::json& node, const std::string& path,
                     const std::set<std::string>& choices) const;

  /// The core's JoinKey and IndexKey.
  static std::string Join(const std::string& path, const std::string& key) {
    return JoinKey(path, key);
  }
  static std::string Index(const std::string& path, std::size_t i) { return IndexKey(path, i); }

 private:
  std::string file_;
};

}  // namespace softmpc
