// ConfigError's message: "FILE: 'KEY': WHY" ("FILE: WHY" when no key is named), and key paths.
#include "common/config_error.h"

#include <utility>

namespace softmpc {

ConfigError::ConfigError(std::string file, std::string key, std::string why)
    : std::runtime_error(file + ": " + (key.empty() ? std::string("") : "'" + key + "': ") + why),
      file_(std::move(file)),
      key_(std::move(key)),
      why_(std::move(why)) {}

std::string JoinKey(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

std::string IndexKey(const std::string& path, std::size_t i) {
  return path + "[" + std::to_string(i) + "]";
}

}  // namespace softmpc
