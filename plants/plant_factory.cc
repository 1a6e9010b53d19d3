#include "plants/plant_factory.h"

#include <fmt/core.h>
#include <yaml-cpp/yaml.h>

#include "common/strict_reader.h"
#include "plants/bullet_plant.h"
#include "plants/cvode_plant.h"
#include "plants/options.h"
#include "plants/twin_plant.h"

namespace softmpc {
namespace {

// A copy of `options` with sensor.seed set, read as if the document had said it (the caller's
// document is not changed). Options or a sensor entry that are not maps are left for the reader
// to refuse.
YAML::Node WithSensorSeed(const YAML::Node& options, std::uint64_t seed) {
  const bool empty = !options || options.IsNull();
  if (!empty && !options.IsMap()) return options;
  YAML::Node o = empty ? YAML::Node(YAML::NodeType::Map) : YAML::Clone(options);
  const YAML::Node& view = o;
  if (view["sensor"] && !view["sensor"].IsNull() && !view["sensor"].IsMap()) return o;
  o["sensor"]["seed"] = seed;
  return o;
}

}  // namespace

std::unique_ptr<Plant> MakePlant(const std::string& type, const ArmModel& controller_arm,
                                 const YAML::Node& options, const std::vector<Obstacle>& obstacles,
                                 std::optional<std::uint64_t> sensor_seed,
                                 const std::string& source, const std::string& options_source) {
  const YAML::Node o = sensor_seed ? WithSensorSeed(options, *sensor_seed) : options;
  if (type == CvodePlant::kName) {
    return std::make_unique<CvodePlant>(controller_arm,
                                        CvodePlantOptionsFromYaml(o, options_source));
  }
  if (type == BulletPlant::kName) {
    BulletPlantOptions opts = BulletPlantOptionsFromYaml(o, options_source);
    opts.obstacles.insert(opts.obstacles.end(), obstacles.begin(), obstacles.end());
    return std::make_unique<BulletPlant>(controller_arm, opts);
  }
  if (type == TwinPlant::kName) {
    const TwinPlantOptions opts = TwinPlantOptionsFromYaml(o, options_source);
    try {
      return std::make_unique<TwinPlant>(controller_arm, opts);
    } catch (const std::invalid_argument& e) {
      ThrowInvalid(options_source, e.what());  // "KEY must …": at KEY
    }
  }
  throw ConfigError(source, "plant.type",
                    fmt::format("unknown plant type '{}' (expected one of: {}, {}, {})", type,
                                CvodePlant::kName, BulletPlant::kName, TwinPlant::kName));
}

std::unique_ptr<Plant> MakePlant(const std::string& type, const ArmModel& controller_arm,
                                 const std::filesystem::path& options_file) {
  const std::string source =
      options_file.empty() ? "the in-class plant options" : options_file.string();
  const YAML::Node options =
      options_file.empty() ? YAML::Node() : LoadPlantOptionsYaml(options_file);
  return MakePlant(type, controller_arm, options, {}, std::nullopt, source, source);
}

}  // namespace softmpc
