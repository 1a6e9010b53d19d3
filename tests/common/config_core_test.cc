// Every config family read through the configuration core: an arm file, plant options,
// controller options, a scenario and a suite, each given (a) an unknown key, (b) a wrong type,
// (c) an out-of-range or zero value and (d) a key in another unit than its SI one, in a file of
// its own. The real loaders must throw a
// ConfigError that names the file and the full key path as the user wrote it.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "common/config_error.h"
#include "common/config_file.h"
#include "controllers/controller.h"
#include "controllers/factory.h"
#include "controllers/mpc_options.h"
#include "experiments/components.h"
#include "experiments/scenario.h"
#include "model/arm_model.h"
#include "plants/options.h"

namespace softmpc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const std::string kSource = SOFTMPC_SOURCE_DIR;

std::string ReadText(const std::string& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// `text` with its first occurrence of `from` replaced by `to` (which must be there).
std::string Edit(std::string text, const std::string& from, const std::string& to) {
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) text.replace(pos, from.size(), to);
  return text;
}

class ConfigFamilies : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("softmpc_config_core_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Writes `text` to a file of its own (named after the test and `tag`).
  std::string Write(const std::string& tag, const std::string& text) {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    const fs::path path = dir_ / (std::string(info->name()) + "_" + tag + ".yaml");
    std::ofstream(path) << text;
    return path.string();
  }

  // `load` must throw a ConfigError at `file` and `key`, its reason containing `why`.
  static void Expect(const std::string& file, const std::string& key, const std::string& why,
                     const std::function<void()>& load) {
    try {
      load();
      ADD_FAILURE() << "no error for " << file << " (" << key << ")";
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.file(), file) << e.what();
      EXPECT_EQ(e.key(), key) << e.what();
      EXPECT_THAT(e.why(), HasSubstr(why)) << e.what();
      EXPECT_THAT(std::string(e.what()), HasSubstr(file + ": '" + key + "': "));
    }
  }

  // One bad edit of a shipped file: `from` replaced by `to` must be refused at `key`.
  struct Case {
    std::string tag, from, to, key, why;
  };
  // Each case written to a file of its own from `text`, loaded by `load(file)`.
  void ExpectAll(const std::string& text, const std::function<void(const std::string&)>& load,
                 const std::vector<Case>& cases) {
    for (const Case& c : cases) {
      const std::string f = Write(c.tag, Edit(text, c.from, c.to));
      Expect(f, c.key, c.why, [&] { load(f); });
    }
  }

  fs::path dir_;
};

TEST_F(ConfigFamilies, ArmFile) {
  ExpectAll(
      ReadText(kSource + "/config/arms/sopra.yaml"), [](const std::string& f) { LoadArmParams(f); },
      {{"unknown", "    damping_nms_per_rad: 0.0025", "    damping_Nms_per_rd: 0.0025",
        "segments[1].damping_Nms_per_rd", "unknown key (allowed: "},
       {"type", "stiffness_nm_per_rad: 0.0737", "stiffness_nm_per_rad: stiff",
        "segments[1].stiffness_nm_per_rad", "expected a number, got 'stiff'"},
       {"range", "p_max_pa: 65000.0", "p_max_pa: -65000.0", "p_max_pa", "must be > 0, got -65000"},
       {"unit", "p_max_pa: 65000.0", "p_max_kpa: 65.0", "p_max_kpa",
        "write 'p_max_pa' (Pa), not 'p_max_kpa' (kPa)"}});
  ExpectAll(ReadText(kSource + "/config/arms/sopra.yaml"),
            [](const std::string& f) { ArmModel::FromYaml(f); },
            {{"valves", "tau_s: 0.06", "tau_s: -0.06", "valves.tau_s", "must be >= 0"}});
}

TEST_F(ConfigFamilies, PlantOptions) {
  ExpectAll(
      ReadText(kSource + "/config/plants/cvode.yaml"),
      [](const std::string& f) { LoadCvodePlantOptions(f); },
      {{"unknown", "  tau_s: null", "  tau: 0.1", "valves.tau",
        "unknown key (allowed: dead_time_s, scale, tau_s)"},
       {"type", "rate_hz: 0.0", "rate_hz: fast", "sensor.rate_hz", "expected a number, got 'fast'"},
       {"range", "  tau_s: null", "  tau_s: 0", "valves.tau_s", "must be > 0"},
       {"unit", "  tau_s: null", "  tau_ms: 60", "valves.tau_ms",
        "write 'tau_s' (s), not 'tau_ms' (ms)"}});
  ExpectAll(ReadText(kSource + "/config/plants/bullet.yaml"),
            [](const std::string& f) { LoadBulletPlantOptions(f); },
            {{"obstacle", "obstacles: []",
              "obstacles:\n  - {shape: sphere, centre_m: [0, 0, -0.2], radius_m: 0.01}"
              "\n  - {shape: sphere, centre_m: [0, 0, -0.2], radius_m: -0.01}",
              "obstacles[1].radius_m", "must be > 0"}});
}

TEST_F(ConfigFamilies, ControllerOptions) {
  const ArmModel model = ArmModel::FromYaml(kSource + "/config/arms/sopra.yaml");
  ExpectAll(
      ReadText(kSource + "/config/controllers/robust_mpc.yaml"),
      [&](const std::string& f) { LoadMpcOptions("robust_mpc", model, LoadYamlFile(f), f); },
      {{"unknown", "  tip: 500.0", "  tipp: 500.0", "weights.tipp", "unknown key (allowed: "},
       {"type", "horizon: 7", "horizon: seven", "horizon", "expected an integer, got 'seven'"},
       {"range", "period_s: 0.06666666666666667", "period_s: 0", "period_s",
        "expected a number in (0, 10], got 0"},
       {"unit", "period_s: 0.06666666666666667", "period_ms: 66.7", "period_ms",
        "write 'period_s' (s), not 'period_ms' (ms)"}});
}

class ScenarioFamilies : public ConfigFamilies {
 protected:
  // The shipped circle scenario with its arm path absolute, so it loads from the temp dir.
  std::string Circle() const {
    return Edit(ReadText(kSource + "/config/scenarios/circle.yaml"), "arm: config/arms/sopra.yaml",
                "arm: " + kSource + "/config/arms/sopra.yaml");
  }
  static PathResolver Resolver() {
    return [](const std::string& p) { return fs::path(p).is_absolute() ? p : kSource + "/" + p; };
  }
};

TEST_F(ScenarioFamilies, Scenario) {
  ExpectAll(Circle(), [](const std::string& f) { LoadScenario(f, Resolver()); },
            {{"unknown", "  radius_m: 0.10", "  radius: 0.10", "reference.radius",
              "unknown key (allowed: "},
             {"type", "rate_hz: 15", "rate_hz: fast", "controller.rate_hz", "expected a number"},
             {"range", "rate_hz: 15", "rate_hz: 0", "controller.rate_hz", "must be > 0, got 0"},
             {"unit", "  radius_m: 0.10", "  radius_cm: 10", "reference.radius_cm",
              "write 'radius_m' (m), not 'radius_cm' (cm)"}});
  // The components' options, at their full path in the scenario file.
  ExpectAll(Circle(),
            [](const std::string& f) {
              const Scenario s = LoadScenario(f, Resolver());
              MakeScenarioController(s, ArmModel::FromYaml(s.arm_file));
            },
            {{"solver", "options: {horizon: 7}", "options: {solver: {type: osqp}}",
              "controller.options.solver.type", "unknown value 'osqp'"},
             {"horizon", "options: {horizon: 7}", "options: {horizn: 7}",
              "controller.options.horizn", "unknown key (allowed: "}});
  ExpectAll(Circle(),
            [](const std::string& f) {
              const Scenario s = LoadScenario(f, Resolver());
              MakePlantFromSpec(s.plant, {}, 1, ArmModel::FromYaml(s.arm_file), s.source);
            },
            {{"plant", "    rtol: 1.0e-6", "    rtol: 1.0e-6\n    valves: {tau_s: -1}",
              "plant.options.valves.tau_s", "must be > 0"}});
}

TEST_F(ScenarioFamilies, Suite) {
  const std::string scenario = Write("scenario", Circle());
  ExpectAll("name: core\nscenarios: [" + scenario + "]\nEND",
            [](const std::string& f) { LoadSuite(f, Resolver()); },
            {{"unknown", "END", "sweep: {name: rate_hz, values: [10], sett: {}}", "sweep.sett",
              "unknown key (allowed: name, set, values)"},
             {"type", "END", "seeds: [1, two]", "seeds[1]", "expected an integer"},
             {"range", "END", "seeds: [-1]", "seeds[0]", "must be >= 0"},
             {"unit", "END", "overrides: {settle_ms: 500}", "overrides.settle_ms",
              "write 'settle_s' (s), not 'settle_ms' (ms)"}});
}

// Every shipped file of every family reads with the current key spellings: loading them all
// (arms, plants, controllers, scenarios with their components, suites) prints no deprecation
// warning. The same capture does see the warning of a file written in an old spelling.
TEST_F(ScenarioFamilies, EveryShippedFileUsesTheCurrentSpellings) {
  auto files = [](const std::string& dir) {
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(kSource + "/config/" + dir))
      if (e.path().extension() == ".yaml") out.push_back(e.path().string());
    std::sort(out.begin(), out.end());
    return out;
  };
  const ArmModel model = ArmModel::FromYaml(kSource + "/config/arms/sopra.yaml");
  std::size_t read = 0;
  ::testing::internal::CaptureStderr();
  for (const auto& f : files("arms")) LoadArmParams(f), ++read;
  LoadCvodePlantOptions(kSource + "/config/plants/cvode.yaml");
  LoadBulletPlantOptions(kSource + "/config/plants/bullet.yaml");
  LoadEstimatorOptions(kSource + "/config/plants/estimator.yaml");
  for (const auto& f : files("controllers")) MakeControllerFromFile(f, model), ++read;
  for (const auto& f : files("scenarios")) {
    const Scenario s = LoadScenario(f, Resolver());
    const ArmModel arm = ArmModel::FromYaml(s.arm_file);
    MakePlantFromSpec(s.plant, {}, 1, arm, s.source);
    MakeScenarioController(s, arm);
    ++read;
  }
  for (const auto& f : files("suites")) ExpandSuite(LoadSuite(f, Resolver()), Resolver()), ++read;
  const std::string shipped = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(shipped.find("deprecated"), std::string::npos) << shipped;
  EXPECT_GE(read, 5u + 6u + 12u + 12u);

  const std::string old =
      Write("old", Edit(ReadText(kSource + "/config/arms/sopra.yaml"), "p_max_pa:", "p_max_Pa:"));
  ::testing::internal::CaptureStderr();
  LoadArmParams(old);
  EXPECT_THAT(::testing::internal::GetCapturedStderr(),
              HasSubstr("'p_max_Pa' is deprecated, write 'p_max_pa'"));
}

}  // namespace
}  // namespace softmpc
