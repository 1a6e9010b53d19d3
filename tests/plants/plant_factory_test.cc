// MakePlant: the one place a plant type becomes a plant, from a YAML node or an options file.
#include "plants/plant_factory.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "plants/bullet_plant.h"
#include "plants/cvode_plant.h"

namespace softmpc {
namespace {

ArmModel Sopra() { return ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml"); }

TEST(PlantFactory, ErrorsNameTheTypesDocumentAndTheOptionsDocument) {
  const ArmModel arm = Sopra();
  try {
    MakePlant("mujoco", arm, YAML::Node(), {}, std::nullopt, "scn.yaml", "scn.yaml (options)");
    FAIL() << "an unknown type was accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "scn.yaml");
    EXPECT_EQ(e.key(), "plant.type");
    EXPECT_EQ(e.why(), "unknown plant type 'mujoco' (expected one of: cvode, bullet, twin)");
  }
  try {
    MakePlant("cvode", arm, YAML::Load("{rtol: 2}"), {}, 1, "scn.yaml", "scn.yaml (options)");
    FAIL() << "rtol 2 was accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "scn.yaml (options)");
  }
}

TEST(PlantFactory, TheSensorSeedReplacesTheOptionsSeedAndObstaclesAreAdded) {
  const ArmModel arm = Sopra();
  const YAML::Node noisy = YAML::Load("{sensor: {position_noise_m: 0.001, seed: 3}}");
  auto tip = [&](const YAML::Node& options, std::optional<std::uint64_t> seed) {
    auto plant = MakePlant("cvode", arm, options, {}, seed, "a", "b");
    plant->Step(0.01, Eigen::VectorXd::Zero(6));
    return MeasuredTip(plant->Measure());
  };
  const Eigen::Vector3d seeded = tip(noisy, 7);
  EXPECT_EQ(seeded, tip(YAML::Load("{sensor: {position_noise_m: 0.001, seed: 7}}"), std::nullopt));
  EXPECT_NE(seeded, tip(noisy, std::nullopt));
  EXPECT_EQ(noisy["sensor"]["seed"].as<int>(), 3);  // the caller's document is unchanged

  Obstacle box;
  box.shape = Obstacle::Shape::kBox;
  box.center = Eigen::Vector3d(0.2, 0, -0.2);
  box.half_extents_m = Eigen::Vector3d(0.01, 0.01, 0.01);
  const auto plant =
      MakePlant("bullet", arm, YAML::Load("{links_per_segment: 2}"), {box}, 1, "a", "b");
  const auto& bullet = dynamic_cast<const BulletPlant&>(*plant);
  ASSERT_EQ(bullet.options().obstacles.size(), 1u);
  EXPECT_EQ(bullet.options().obstacles[0].center, box.center);
  EXPECT_EQ(bullet.options().links_per_segment, 2);
}

TEST(PlantFactory, AnOptionsFileOrTheInClassDefaults) {
  const ArmModel arm = Sopra();
  const auto defaults = MakePlant("cvode", arm);
  EXPECT_EQ(dynamic_cast<const CvodePlant&>(*defaults).options().rtol, CvodePlantOptions{}.rtol);
  const auto from_file = MakePlant("bullet", arm, SOFTMPC_SOURCE_DIR "/config/plants/bullet.yaml");
  EXPECT_EQ(dynamic_cast<const BulletPlant&>(*from_file).options().links_per_segment,
            LoadBulletPlantOptions(SOFTMPC_SOURCE_DIR "/config/plants/bullet.yaml")
                .links_per_segment);
}

}  // namespace
}  // namespace softmpc
