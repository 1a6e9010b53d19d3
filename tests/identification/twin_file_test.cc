// The twin's options file as identify --fit twin writes it (identification/twin_fit.h, TwinYaml)
// is the file the twin reads (plants/options.h, TwinPlantOptionsFromYaml).
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "identification/twin_fit.h"
#include "plants/options.h"

namespace softmpc {
namespace {

// The file identify --fit twin writes reads back as the twin's options: the damping part on at
// the scale given (the closed-loop fit's), off without one; the fitted numbers as written; the arm
// variation on with its σ when fitted.
TEST(TwinFile, TheWrittenFileReadsBackWithItsDampingPart) {
  TwinParams p;
  p.arm_file = "sopra_identified.yaml";
  p.disturbance_std_nm = Eigen::Vector4d(0.01, 0.02, 0.003, 0.004);
  p.disturbance_correlation_time_s = Eigen::Vector4d(5, 4, 3, 0.2);
  p.valves.assign(6, ValveResponse{});
  p.q_noise_rad = Eigen::Vector4d(0.01, 0.01, 0.02, 0.02);
  for (double scale : {0.3, 0.0}) {
    p.damping_scale = scale;
    const TwinPlantOptions o = TwinPlantOptionsFromYaml(YAML::Load(TwinYaml(p, "test")), "test");
    EXPECT_EQ(o.damping.enabled, scale > 0);
    EXPECT_DOUBLE_EQ(o.damping.scale, scale > 0 ? scale : 1.0);
    EXPECT_DOUBLE_EQ(o.disturbance.std_nm[1], 0.02);
    EXPECT_DOUBLE_EQ(o.measurement.q_noise_rad[3], 0.02);
    EXPECT_FALSE(o.arm_variation.enabled);  // none fitted
  }
  // The arm variation, when fitted, is written on with its σ per segment.
  p.stiffness_log_std = Eigen::Vector2d(0.07, 0.11);
  const TwinPlantOptions o = TwinPlantOptionsFromYaml(YAML::Load(TwinYaml(p, "test")), "test");
  EXPECT_TRUE(o.arm_variation.enabled);
  ASSERT_EQ(o.arm_variation.stiffness_log_std.size(), 2);
  EXPECT_DOUBLE_EQ(o.arm_variation.stiffness_log_std[1], 0.11);
}

}  // namespace
}  // namespace softmpc
