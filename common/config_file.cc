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

std::size_t InvalidUtf8At(const std::string& s) {
  const auto* b = reinterpret_cast<const unsigned char*>(s.data());
  const std::size_t n = s.size();
  for (std::size_t i = 0; i < n;) {
    const unsigned char c = b[i];
    int len = 0;
    unsigned min = 0;
    if (c < 0x80) { ++i; continue; }
    if ((c & 0xE0) == 0xC0) len = 2, min = 0x80;
    else if ((c & 0xF0) == 0xE0) len = 3, min = 0x800;
    else if ((c & 0xF8) == 0xF0) len = 4, min = 0x10000;
    else return i;
    if (i + len > n) return i;
    unsigned cp = c & (0xFF >> (len + 1));
    for (int k = 1; k < len; ++k) {
      if ((b[i + k] & 0xC0) != 0x80) return i;
      cp = (cp << 6) | (b[i + k] & 0x3F);
    }
    if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return i;
    i += len;
  }
  return std::string::npos;
}

namespace {

void RejectInvalidUtf8(const YAML::Node& node, const std::string& file, const std::string& path) {
  auto check = [&](const YAML::Node& n, const std::string& key, const char* what) {
    if (!n.IsScalar()) return;
    const std::string& text = n.Scalar();
    const std::size_t at = InvalidUtf8At(text);
    if (at == std::string::npos) return;
    const YAML::Mark m = n.Mark();
    throw ConfigError(file, key,
                      fmt::format("{} holds a byte that is not UTF-8 (0x{:02X}, byte {} of it, "
                                  "line {}, column {}); softmpc reads its files as UTF-8",
                                  what, static_cast<unsigned char>(text[at]), at + 1, m.line + 1,
                                  m.column + 1));
  };
  if (node.IsMap()) {
    for (const auto& kv : node) {
      // A key is named by its valid prefix (its bytes would garble the message).
      std::string key = kv.first.IsScalar() ? kv.first.Scalar() : std::string("<complex key>");
      const std::size_t bad = InvalidUtf8At(key);
      if (bad != std::string::npos) key = key.substr(0, bad) + "?";
      const std::string child = JoinKey(path, key);
      check(kv.first, child, "the key");
      check(kv.second, child, "the value");
      RejectInvalidUtf8(kv.second, file, child);
    }
  } else if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      check(node[i], IndexKey(path, i), "the value");
      RejectInvalidUtf8(node[i], file, IndexKey(path, i));
    }
  } else if (path.empty()) {
    check(node, "", "the document");
  }
}

}  // namespace

void RejectDuplicateYamlKeys(const YAML::Node& node, const std::string& file) {
  RejectInvalidUtf8(node, file, "");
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
