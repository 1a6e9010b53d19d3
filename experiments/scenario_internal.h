// Internal to the scenario and suite readers (not part of the public API): the helpers more
// than one of their files uses, each defined in the file named above it.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "experiments/reference.h"
#include "experiments/scenario.h"

namespace softmpc {

class JsonReader;

namespace scenario_internal {

// scenario_paths.cc
std::string ResolvePath(const std::string& path, const std::string& relative_to,
                        const PathResolver& resolve);
std::string NotFound(const std::string& what, const std::string& path,
                     const std::string& relative_to);

// reference_io.cc
nlohmann::json Vec(const Eigen::Vector3d& v);
// `source` is the scenario file: a recorded reference's file is found from it (ResolvePath);
// with check_files false a missing file leaves the spec without rows instead of failing.
ReferenceSpec ParseReference(const JsonReader& r, const nlohmann::json& node,
                             const std::string& path, const std::string& source,
                             const PathResolver& resolve, bool check_files);
nlohmann::json ReferenceToJson(const ReferenceSpec& s);

// scenario.cc
void CheckName(const JsonReader& r, const std::string& name, const std::string& path);
extern const std::set<std::string> kScenarioKeys;

// scenario_overrides.cc
void CheckSettableKey(const JsonReader& r, const std::string& path, const std::string& key,
                      const std::set<std::string>& refused, const std::string& who);
void SetDottedKey(nlohmann::json* doc, const std::string& path, const nlohmann::json& value,
                  const JsonReader& r, const std::string& key);

}  // namespace scenario_internal
}  // namespace softmpc
