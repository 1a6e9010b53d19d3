// Plant options: shipped YAML files equal the in-class defaults, unknown keys and bad values
// are refused with the key named.
#include "plants/options.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <fstream>

#include "model/arm_model.h"

namespace softmpc {
namespace {

#define CONFIG_DIR SOFTMPC_SOURCE_DIR "/config/plants/"

TEST(PlantOptions, ShippedYamlMirrorsInClassDefaults) {
  const CvodePlantOptions c = LoadCvodePlantOptions(CONFIG_DIR "cvode.yaml");
  const CvodePlantOptions cd;
  EXPECT_EQ(c.rtol, cd.rtol);
  EXPECT_EQ(c.atol, cd.atol);
  EXPECT_EQ(c.atol_pa, cd.atol_pa);
  EXPECT_EQ(c.max_steps, cd.max_steps);
  EXPECT_EQ(c.max_step_s, cd.max_step_s);
  EXPECT_EQ(c.mismatch.arm_file, "");
  EXPECT_EQ(c.mismatch.stiffness_scale, 1.0);
  EXPECT_FALSE(c.valves.tau_s.has_value());
  EXPECT_EQ(c.sensor.seed, cd.sensor.seed);
  EXPECT_EQ(c.sensor.rate_hz, cd.sensor.rate_hz);

  const BulletPlantOptions b = LoadBulletPlantOptions(CONFIG_DIR "bullet.yaml");
  const BulletPlantOptions bd;
  EXPECT_EQ(b.links_per_segment, bd.links_per_segment);
  EXPECT_EQ(b.substep_s, bd.substep_s);
  EXPECT_EQ(b.twist_stiffness_ratio, bd.twist_stiffness_ratio);
  EXPECT_EQ(b.twist_damping_ratio, bd.twist_damping_ratio);
  EXPECT_EQ(b.damping_update_substeps, bd.damping_update_substeps);
  EXPECT_EQ(b.solver_iterations, bd.solver_iterations);
  EXPECT_EQ(b.obstacle_margin_m, bd.obstacle_margin_m);
  EXPECT_TRUE(b.obstacles.empty());

  const EstimatorOptions e = LoadEstimatorOptions(CONFIG_DIR "estimator.yaml");
  EXPECT_EQ(e.derivative_cutoff_hz, EstimatorOptions{}.derivative_cutoff_hz);
  EXPECT_EQ(e.velocity, EstimatorOptions::Velocity::kSteps);
  EXPECT_EQ(EstimatorOptionsFromYaml(YAML::Load("velocity: frames"), "t.yaml").velocity,
            EstimatorOptions::Velocity::kFrames);
  try {
    EstimatorOptionsFromYaml(YAML::Load("velocity: filtered"), "t.yaml");
    ADD_FAILURE() << "an unknown velocity was accepted";
  } catch (const std::exception& ex) {
    EXPECT_NE(std::string(ex.what()).find("velocity"), std::string::npos) << ex.what();
    EXPECT_NE(std::string(ex.what()).find("frames"), std::string::npos) << ex.what();
  }
}

TEST(PlantOptions, ReadsValuesAndObstacles) {
  const YAML::Node n = YAML::Load(R"(
links_per_segment: 12
mismatch: {stiffness_scale: 1.2, mass_scale: 0.9}
valves: {tau_s: 0.1}
sensor: {rate_hz: 120, position_noise_m: 0.001, seed: 99}
obstacles:
  - {shape: sphere, centre_m: [0.1, 0, -0.2], radius_m: 0.03}
  - {shape: box, centre_m: [0, 0.1, -0.2], half_extents_m: [0.01, 0.02, 0.03]}
  - {shape: cylinder, centre_m: [0, -0.1, -0.2], radius_m: 0.02, half_height_m: 0.05}
)");
  const BulletPlantOptions b = BulletPlantOptionsFromYaml(n, "test");
  EXPECT_EQ(b.links_per_segment, 12);
  EXPECT_EQ(b.mismatch.stiffness_scale, 1.2);
  EXPECT_EQ(b.mismatch.mass_scale, 0.9);
  EXPECT_EQ(*b.valves.tau_s, 0.1);
  EXPECT_FALSE(b.valves.dead_time_s.has_value());
  EXPECT_EQ(b.sensor.rate_hz, 120);
  EXPECT_EQ(b.sensor.seed, 99u);
  ASSERT_EQ(b.obstacles.size(), 3u);
  EXPECT_EQ(b.obstacles[1].shape, Obstacle::Shape::kBox);
  EXPECT_EQ(b.obstacles[1].half_extents_m, Eigen::Vector3d(0.01, 0.02, 0.03));
  EXPECT_EQ(b.obstacles[2].half_height_m, 0.05);
}

void ExpectConfigError(const std::string& yaml, const std::string& key_part, bool bullet) {
  try {
    if (bullet) {
      BulletPlantOptionsFromYaml(YAML::Load(yaml), "test.yaml");
    } else {
      CvodePlantOptionsFromYaml(YAML::Load(yaml), "test.yaml");
    }
    ADD_FAILURE() << "no error for: " << yaml;
  } catch (const ConfigError& e) {
    EXPECT_NE(e.key().find(key_part), std::string::npos) << e.what();
    EXPECT_EQ(e.file(), "test.yaml");
  }
}

TEST(PlantOptions, RefusesUnknownKeysAndBadValues) {
  ExpectConfigError("rtoll: 1e-6", "rtoll", false);
  ExpectConfigError("mismatch: {stiffness: 2}", "mismatch.stiffness", false);
  ExpectConfigError("sensor: {noise: 2}", "sensor.noise", false);
  ExpectConfigError("rtol: -1", "", false);
  ExpectConfigError("rtol: abc", "rtol", false);
  ExpectConfigError("rtol: .nan", "rtol", false);
  ExpectConfigError("mismatch: {mass_scale: 0}", "mismatch", false);
  ExpectConfigError("valves: {tau_s: 0}", "valves", false);
  ExpectConfigError("valves: {scale: 1.0e+308}", "valves.scale", false);  // was accepted
  ExpectConfigError("valves: {scale: 101}", "valves.scale", true);
  ExpectConfigError("sensor: {rate_hz: -5}", "sensor", false);
  ExpectConfigError("links_per_segment: 0", "", true);
  ExpectConfigError("obstacles: [{shape: cone, centre_m: [0, 0, 0]}]", "obstacles[0].shape", true);
  ExpectConfigError("obstacles: [{shape: sphere, centre_m: [0, 0, 0], radius_m: -1}]",
                    "obstacles[0]", true);
  ExpectConfigError("obstacles: [{shape: sphere, centre_m: [0, 0], radius_m: 1}]",
                    "obstacles[0].centre_m", true);
  ExpectConfigError(
      "obstacles: [{shape: sphere, centre_m: [0, 0, 0], radius_m: 1, half_height_m: 2}]",
      "obstacles[0].half_height_m", true);
  EXPECT_THROW(LoadCvodePlantOptions("/nonexistent/cvode.yaml"), ConfigError);
}

// Finite but absurd values and repeated keys are refused, naming the key.
TEST(PlantOptions, RefusesPhysicallyAbsurdValuesAndDuplicateKeys) {
  ExpectConfigError("links_per_segment: 100000", "", true);
  ExpectConfigError("mismatch: {stiffness_scale: 1.0e6}", "mismatch", false);
  ExpectConfigError("valves: {dead_time_s: 40000}", "valves", false);
  ExpectConfigError("sensor: {position_noise_m: 5}", "sensor", false);
  ExpectConfigError("max_step_s: 1.0e9", "", false);
  ExpectConfigError("obstacles: [{shape: sphere, centre_m: [0, 0, 4.0e9], radius_m: 1}]",
                    "obstacles[0]", true);
  const std::string file = ::testing::TempDir() + "/dup_cvode.yaml";
  {
    std::ofstream out(file);
    out << "rtol: 1.0e-6\natol: 1.0e-8\nrtol: 1.0e-3\n";
  }
  try {
    LoadCvodePlantOptions(file);
    ADD_FAILURE() << "duplicate key accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), file);
    EXPECT_EQ(e.key(), "rtol");
    EXPECT_NE(e.why().find("duplicate key (line 3, column 1; first at line 1)"), std::string::npos)
        << e.why();
  }
}

TEST(PlantOptions, IsValidExplains) {
  BulletPlantOptions b;
  std::string why;
  EXPECT_TRUE(b.IsValid(&why));
  b.substep_s = 0;
  EXPECT_FALSE(b.IsValid(&why));
  EXPECT_NE(why.find("substep_s"), std::string::npos);
  CvodePlantOptions c;
  c.sensor.position_noise_m = -1;
  EXPECT_FALSE(c.IsValid(&why));
  EXPECT_NE(why.find("position_noise_m"), std::string::npos);
}

}  // namespace
}  // namespace softmpc
