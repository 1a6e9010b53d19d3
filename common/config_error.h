// ConfigError: the one exception every configuration reader throws (arm files, plant and
// controller options, scenarios, suites, command-line overrides), and the key paths it names.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>

namespace softmpc {

/// Bad configuration: names the file, the key (dotted path, e.g. `segments[1].mass_kg`) and
/// what was expected. what() is "FILE: 'KEY': WHY", or "FILE: WHY" without a key.
class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string file, std::string key, std::string why);
  const std::string& file() const { return file_; }
  const std::string& key() const { return key_; }
  const std::string& why() const { return why_; }

 private:
  std::string file_, key_, why_;
};

/// Key paths as a user writes them: JoinKey("valves", "tau_s") is "valves.tau_s" (just the key
/// at the root, path ""), IndexKey("segments", 1) is "segments[1]".
std::string JoinKey(const std::string& path, const std::string& key);
std::string IndexKey(const std::string& path, std::size_t i);

}  // namespace softmpc
