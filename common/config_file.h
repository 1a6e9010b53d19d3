// Configuration files: loading YAML (a missing file, a syntax error or a repeated key is a
// ConfigError) and the YAML <-> JSON conversions scenarios and suites use to merge overrides.
#pragma once

#include <cstddef>
#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <string>

namespace YAML {
class Node;
}

namespace softmpc {

/// The byte offset of the first invalid UTF-8 sequence in `s`, or std::string::npos (overlong
/// forms, surrogates and code points beyond U+10FFFF are invalid, as in RFC 3629).
std::size_t InvalidUtf8At(const std::string& s);

/// Throws ConfigError naming `file`, the key path and the line and column if a key or a value
/// in `node` is not valid UTF-8 (nlohmann's JSON, which every configuration passes through,
/// refuses it later with no file or key) or if any mapping repeats a key (YAML readers would
/// silently keep one of them).
void RejectDuplicateYamlKeys(const YAML::Node& node, const std::string& file);

/// Every YAML file the project reads goes through this: ConfigError(file, "", why) when the file
/// is missing or unreadable, a syntax error with its line and column, text that is not UTF-8,
/// or a repeated key.
YAML::Node LoadYamlFile(const std::filesystem::path& file);

/// A YAML tree as JSON: plain scalars become integers, numbers or booleans when they parse as
/// such, strings otherwise; quoted scalars stay strings.
nlohmann::json YamlToJson(const YAML::Node& node);
/// JSON back to YAML (for options forwarded to factories that read YAML).
YAML::Node JsonToYaml(const nlohmann::json& json);
/// Reads a YAML file as JSON; a missing file, a syntax error or a mapping that repeats a key is
/// a ConfigError naming it (and the line and column).
nlohmann::json LoadYamlFileAsJson(const std::string& file);

}  // namespace softmpc
