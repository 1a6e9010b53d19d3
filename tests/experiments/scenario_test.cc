#include "experiments/scenario.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "common/json_reader.h"
#include "test_helpers.h"

namespace softmpc {
namespace {

using ::testing::HasSubstr;
using testing::SourceResolver;
using testing::TestData;

constexpr const char* kGood = R"(
name: good
arm: config/arms/sopra.yaml
plant: {type: fake, step_s: 0.01}
controller: {type: fake_tracker, rate_hz: 10}
reference: {type: circle, centre_m: [0, 0, -0.26], radius_m: 0.1, period_s: 10, turns: 2}
)";

TEST(Scenario, ParsesEveryKeyAndDefaults) {
  const Scenario s = LoadScenario(TestData("fake_circle.yaml"), SourceResolver());
  EXPECT_EQ(s.name, "fake_circle");
  EXPECT_EQ(s.plant.type, "fake");
  EXPECT_EQ(s.plant.name, "fake");
  EXPECT_DOUBLE_EQ(s.plant_step_s, 0.01);
  EXPECT_DOUBLE_EQ(s.plant.options.at("noise_m").get<double>(), 0.001);
  EXPECT_DOUBLE_EQ(s.control_rate_hz, 10);
  EXPECT_EQ(s.reference.type, ReferenceType::kCircle);
  EXPECT_DOUBLE_EQ(s.reference.radius_m, 0.05);
  ASSERT_EQ(s.obstacles.size(), 1u);
  EXPECT_DOUBLE_EQ(s.obstacles[0].center.x(), -0.05);
  EXPECT_EQ(s.seed, 3u);
  EXPECT_EQ(s.delay.model, DelayModel::kNone);
  EXPECT_EQ(s.initial, InitialState::kAtReference);
  EXPECT_TRUE(std::filesystem::exists(s.arm_file));

  // Duration defaults to the reference's end plus settle_s.
  const Scenario sq = LoadScenario(TestData("fake_square.yaml"), SourceResolver());
  EXPECT_DOUBLE_EQ(sq.duration_s, 8 + 1);
}

// Field by field against the scenario as parsed from its file, for every shipped scenario (the
// faults, the obstacles, the figure-8, the monitor block): a field the writer forgets or writes
// wrong fails here, where comparing the writer's output with itself could not.
void ExpectSameScenario(const Scenario& a, const Scenario& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.arm_file, b.arm_file);
  for (const ComponentSpec* x : {&a.plant, &a.controller, &a.estimator}) {
    const ComponentSpec* y = x == &a.plant ? &b.plant : x == &a.controller ? &b.controller
                                                                           : &b.estimator;
    EXPECT_EQ(x->type, y->type);
    EXPECT_EQ(x->name, y->name);
  }
  EXPECT_EQ(a.plant.options, b.plant.options);
  EXPECT_EQ(a.controller.options, b.controller.options);
  EXPECT_EQ(a.estimator.options, b.estimator.options);
  EXPECT_EQ(a.plant_step_s, b.plant_step_s);
  EXPECT_EQ(a.control_rate_hz, b.control_rate_hz);
  const ReferenceSpec &ra = a.reference, &rb = b.reference;
  EXPECT_EQ(ra.type, rb.type);
  EXPECT_EQ(ra.centre_m, rb.centre_m);
  EXPECT_EQ(ra.radius_m, rb.radius_m);
  EXPECT_EQ(ra.side_m, rb.side_m);
  EXPECT_EQ(ra.width_m, rb.width_m);
  EXPECT_EQ(ra.height_m, rb.height_m);
  EXPECT_EQ(ra.period_s, rb.period_s);
  EXPECT_EQ(ra.turns, rb.turns);
  EXPECT_EQ(ra.start_angle_deg, rb.start_angle_deg);
  EXPECT_EQ(ra.clockwise, rb.clockwise);
  EXPECT_EQ(ra.start_s, rb.start_s);
  EXPECT_EQ(ra.points, rb.points);
  EXPECT_EQ(ra.hold_s, rb.hold_s);
  EXPECT_EQ(ra.point, rb.point);
  EXPECT_EQ(ra.file, rb.file);
  EXPECT_EQ(ra.time_column, rb.time_column);
  EXPECT_EQ(ra.columns, rb.columns);
  ASSERT_EQ(!ra.table, !rb.table);
  if (ra.table) {
    EXPECT_EQ(ra.table->time_s, rb.table->time_s);
    EXPECT_EQ(ra.table->points_m, rb.table->points_m);
  }
  ASSERT_EQ(a.obstacles.size(), b.obstacles.size());
  for (std::size_t i = 0; i < a.obstacles.size(); ++i) {
    EXPECT_EQ(a.obstacles[i].center, b.obstacles[i].center);
    EXPECT_EQ(a.obstacles[i].shape, b.obstacles[i].shape);
    EXPECT_EQ(a.obstacles[i].radius_m, b.obstacles[i].radius_m);
    EXPECT_EQ(a.obstacles[i].half_extents_m, b.obstacles[i].half_extents_m);
    EXPECT_EQ(a.obstacles[i].half_height_m, b.obstacles[i].half_height_m);
    EXPECT_EQ(a.obstacles[i].hole_radius_m, b.obstacles[i].hole_radius_m);
  }
  EXPECT_EQ(a.duration_s, b.duration_s);
  EXPECT_EQ(a.settle_s, b.settle_s);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.delay.model, b.delay.model);
  EXPECT_EQ(a.delay.fixed_s, b.delay.fixed_s);
  EXPECT_EQ(a.initial, b.initial);
  EXPECT_EQ(a.initial_log, b.initial_log);
  EXPECT_EQ(a.initial_q_rad, b.initial_q_rad);
  EXPECT_EQ(a.initial_p_pa, b.initial_p_pa);
  EXPECT_EQ(a.metrics_skip_s, b.metrics_skip_s);
  EXPECT_EQ(a.metrics_max_lag_s, b.metrics_max_lag_s);
  ASSERT_EQ(a.faults.size(), b.faults.size());
  for (std::size_t i = 0; i < a.faults.size(); ++i) {
    const FaultSpec &fa = a.faults[i], &fb = b.faults[i];
    EXPECT_EQ(fa.type, fb.type);
    EXPECT_EQ(fa.start_s, fb.start_s);
    EXPECT_EQ(fa.duration_s, fb.duration_s);
    EXPECT_EQ(fa.chamber, fb.chamber);
    EXPECT_EQ(fa.offset_m, fb.offset_m);
    EXPECT_EQ(fa.leak_fraction, fb.leak_fraction);
    EXPECT_EQ(fa.bias_pa, fb.bias_pa);
  }
  EXPECT_TRUE(a.monitor == b.monitor);
}

TEST(Scenario, ResolvedDocumentReadsBackToTheSameScenario) {
  std::vector<std::string> files = {TestData("fake_circle.yaml")};
  for (const auto& e :
       std::filesystem::directory_iterator(testing::SourceDir() + "/config/scenarios"))
    if (e.path().extension() == ".yaml") files.push_back(e.path().string());
  int with_faults = 0, with_obstacles = 0, with_solids = 0, recorded = 0;
  for (const auto& f : files) {
    SCOPED_TRACE(f);
    const Scenario s = LoadScenario(f, SourceResolver());
    const Scenario again = ParseScenario(ScenarioToJson(s), "meta.json", SourceResolver());
    ExpectSameScenario(s, again);
    with_faults += !s.faults.empty();
    with_obstacles += !s.obstacles.empty();
    for (const auto& o : s.obstacles) with_solids += o.shape != Obstacle::Shape::kSphere;
    recorded += s.reference.type == ReferenceType::kRecorded && s.initial == InitialState::kFromLog;
  }
  EXPECT_GE(recorded, 1);  // replay_mpc_6
  EXPECT_GE(with_faults, 1);
  EXPECT_GE(with_obstacles, 1);
  EXPECT_GE(with_solids, 1);  // the narrow hole's plate
}

TEST(Scenario, EveryShippedScenarioAndSuiteIsValid) {
  int scenarios = 0, suites = 0;
  for (const auto& e :
       std::filesystem::directory_iterator(testing::SourceDir() + "/config/scenarios")) {
    if (e.path().extension() != ".yaml") continue;
    SCOPED_TRACE(e.path().string());
    EXPECT_NO_THROW(LoadScenario(e.path().string(), SourceResolver()));
    ++scenarios;
  }
  for (const auto& e :
       std::filesystem::directory_iterator(testing::SourceDir() + "/config/suites")) {
    if (e.path().extension() != ".yaml") continue;
    SCOPED_TRACE(e.path().string());
    EXPECT_NO_THROW(ExpandSuite(LoadSuite(e.path().string(), SourceResolver()), SourceResolver()));
    ++suites;
  }
  EXPECT_GE(scenarios, 4);
  EXPECT_GE(suites, 4);
}

struct BadCase {
  const char* what;
  std::string yaml;  // the document, or a replacement applied to kGood
  const char* key;   // expected key path in the error
  const char* message;
};

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const auto pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  return s.replace(pos, from.size(), to);
}

// A scenario read from the working directory with an arm file beside it records the arm as an
// absolute path, so its resolved document (meta.json) names the same file when read from another
// directory, as the report does; a relative record would not be found there (or would be
// replaced by a shipped file of the same name).
TEST(Scenario, AnArmFoundFromTheWorkingDirectoryIsRecordedAbsolute) {
  const auto dir = testing::TempDir("cwd");
  const auto elsewhere = testing::TempDir("elsewhere");
  std::filesystem::copy_file(testing::SourceDir() + "/config/arms/sopra.yaml", dir / "my_arm.yaml");
  testing::WriteText((dir / "s.yaml").string(),
                     Replace(testing::Slurp(TestData("fake_circle.yaml")),
                             "arm: config/arms/sopra.yaml", "arm: my_arm.yaml"));
  const auto cwd = std::filesystem::current_path();
  std::filesystem::current_path(dir);
  Scenario s;
  try {
    s = LoadScenario("s.yaml", SourceResolver());
  } catch (...) {
    std::filesystem::current_path(cwd);
    throw;
  }
  std::filesystem::current_path(elsewhere);
  EXPECT_TRUE(std::filesystem::path(s.arm_file).is_absolute()) << s.arm_file;
  EXPECT_EQ(s.arm_file, (dir / "my_arm.yaml").lexically_normal().string());
  Scenario again;
  EXPECT_NO_THROW(again = ParseScenario(ScenarioToJson(s), "meta.json", SourceResolver()));
  std::filesystem::current_path(cwd);
  EXPECT_EQ(again.arm_file, s.arm_file);
}

// The shipped twin's files (its arm and its residual) are resolved next to config/plants/twin.yaml,
// recorded absolute, so a scenario that turns the residual on runs from any directory.
TEST(Scenario, TheTwinsResidualFileIsResolvedNextToItsOptionsFile) {
  const auto dir = testing::TempDir("twin_residual");
  std::string yaml = testing::Slurp(TestData("fake_circle.yaml"));
  const std::size_t at = yaml.find("plant: {type: fake");
  ASSERT_NE(at, std::string::npos);
  yaml.replace(at, yaml.find('\n', at) - at,
               "plant: {type: twin, step_s: 0.01, options: {residual: {enabled: true}}}");
  testing::WriteText((dir / "s.yaml").string(), yaml);
  const Scenario s = LoadScenario((dir / "s.yaml").string(), SourceResolver());
  const std::string file = s.plant.options["residual"]["file"].get<std::string>();
  EXPECT_TRUE(std::filesystem::path(file).is_absolute()) << file;
  EXPECT_TRUE(std::filesystem::equivalent(
      file, testing::SourceDir() + "/config/residuals/sopra_identified.yaml")) << file;
  EXPECT_TRUE(s.plant.options["residual"]["enabled"].get<bool>());
}

TEST(Scenario, BadFilesNameFileKeyAndProblem) {
  const std::string g = kGood;
  const std::vector<BadCase> cases = {
      {"unknown top-level key", g + "colour: red\n", "colour", "unknown key"},
      {"unknown nested key", Replace(g, "radius_m: 0.1", "radius: 0.1"), "reference.radius",
       "unknown key"},
      {"missing key", Replace(g, "plant: {type: fake, step_s: 0.01}\n", ""), "plant",
       "missing required key"},
      {"missing nested key", Replace(g, ", period_s: 10", ""), "reference.period_s",
       "missing required key"},
      {"wrong type", Replace(g, "rate_hz: 10", "rate_hz: fast"), "controller.rate_hz",
       "expected a number"},
      {"out of range", Replace(g, "radius_m: 0.1", "radius_m: -0.1"), "reference.radius_m",
       "must be > 0"},
      {"bad choice", Replace(g, "type: circle", "type: spiral"), "reference.type",
       "unknown value 'spiral'"},
      {"bad vector", Replace(g, "[0, 0, -0.26]", "[0, 0]"), "reference.centre_m",
       "expected a list of 3 numbers"},
      {"missing arm", Replace(g, "config/arms/sopra.yaml", "no/such/arm.yaml"), "arm", "not found"},
      {"plant step too long", Replace(g, "step_s: 0.01", "step_s: 0.5"), "plant.step_s",
       "longer than the control period"},
      {"bad obstacle", g + "obstacles: [{centre_m: [0, 0, 0]}]\n", "obstacles[0].radius_m",
       "missing required key"},
      {"unknown shape", g + "obstacles: [{shape: torus, centre_m: [0, 0, 0], radius_m: 1}]\n",
       "obstacles[0].shape", "unknown shape 'torus'"},
      {"plate without its hole", g + "obstacles: [{shape: plate_with_hole, centre_m: [0, 0, 0], "
       "radius_m: 0.1, half_height_m: 0.005}]\n", "obstacles[0].hole_radius_m",
       "missing required key"},
      {"hole wider than the plate", g + "obstacles: [{shape: plate_with_hole, centre_m: [0, 0, "
       "0], radius_m: 0.1, hole_radius_m: 0.2, half_height_m: 0.005}]\n",
       "obstacles[0].hole_radius_m", "must be < radius_m"},
      {"a box's key on a sphere", g + "obstacles: [{centre_m: [0, 0, 0], radius_m: 0.1, "
       "half_extents_m: [1, 1, 1]}]\n", "obstacles[0].half_extents_m", "unknown key"},
      {"flat box", g + "obstacles: [{shape: box, centre_m: [0, 0, 0], half_extents_m: [0.1, 0, "
       "0.1]}]\n", "obstacles[0].half_extents_m", "must be > 0"},
      {"bad delay", g + "delay: {model: fixed}\n", "delay.fixed_s", "missing required key"},
      {"negative seed", g + "seed: -1\n", "seed", "must be >= 0"},
      {"bad name", Replace(g, "name: good", "name: a/b"), "name", "may contain only"},
      {"not a mapping", "- 1\n- 2\n", "", "expected a mapping"},
      {"syntax error", "plant: {type: [\n", "", "YAML syntax error"},
  };
  const auto dir = testing::TempDir("bad");
  for (const auto& c : cases) {
    SCOPED_TRACE(c.what);
    const std::string file = (dir / "bad.yaml").string();
    testing::WriteText(file, c.yaml);
    try {
      LoadScenario(file, SourceResolver());
      ADD_FAILURE() << "no error for: " << c.what;
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.file(), file);
      EXPECT_EQ(e.key(), c.key);
      EXPECT_THAT(e.why(), HasSubstr(c.message));
      EXPECT_THAT(std::string(e.what()), HasSubstr(file));
    }
  }
}

// Issue 31 item 10: a byte that is not UTF-8 reached nlohmann's JSON, whose "invalid UTF-8
// byte" error named neither the file nor the key. Now the YAML reader names both (and the line),
// --set names itself, and a resolved path (a directory named in Latin-1) names its key.
TEST(Scenario, TextThatIsNotUtf8IsNamedWithFileKeyAndLine) {
  const auto dir = testing::TempDir("utf8");
  const std::string g = kGood;
  struct Case {
    std::string what, yaml, key, message;
  };
  for (const Case& c : std::vector<Case>{
           {"a quoted value", Replace(g, "period_s: 10", "period_s: \"10\xe9\""),
            "reference.period_s", "(0xE9, byte 3 of it, line 6, column"},
           {"a plain value", Replace(g, "type: circle", "type: circ\xe9"), "reference.type",
            "not UTF-8 (0xE9"},
           {"a key", g + "caf\xe9: 1\n", "caf?", "the key holds a byte that is not UTF-8"},
           {"a truncated sequence", g + "note: \"\xe2\x82\"\n", "note", "not UTF-8 (0xE2"},
           {"an overlong slash", g + "note: \"\xc0\xaf\"\n", "note", "not UTF-8 (0xC0"}}) {
    SCOPED_TRACE(c.what);
    const std::string file = (dir / "bad.yaml").string();
    testing::WriteText(file, c.yaml);
    try {
      LoadScenario(file, SourceResolver());
      ADD_FAILURE() << "no error";
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.file(), file);
      EXPECT_EQ(e.key(), c.key);
      EXPECT_THAT(e.why(), HasSubstr(c.message));
    }
  }
  // UTF-8 itself is text like any other.
  testing::WriteText(dir / "ok.yaml", g + "# caf\xc3\xa9, \xe2\x82\xac\n");
  EXPECT_NO_THROW(LoadScenario((dir / "ok.yaml").string(), SourceResolver()));
  // --set.
  try {
    ParseSetOverride("plant.options.x=caf\xe9");
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "--set");
    EXPECT_THAT(e.why(), HasSubstr("'plant.options.x=caf?...': byte 20 (0xE9) is not UTF-8"));
  }
  // A path resolved into the scenario: the arm next to a scenario in a Latin-1 directory.
  const auto latin1 = dir / "caf\xe9";
  std::filesystem::create_directories(latin1);
  std::filesystem::copy_file(testing::SourceDir() + "/config/arms/sopra.yaml", latin1 / "arm.yaml",
                             std::filesystem::copy_options::overwrite_existing);
  testing::WriteText(latin1 / "s.yaml", Replace(g, "config/arms/sopra.yaml", "arm.yaml"));
  try {
    LoadScenario((latin1 / "s.yaml").string(), SourceResolver());
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "arm");
    EXPECT_THAT(e.why(), HasSubstr("is not UTF-8 (byte"));
  }
}

TEST(Suite, ExpandsScenariosControllersPlantsSeedsInOrder) {
  const SuiteSpec suite = LoadSuite(TestData("fake_suite.yaml"), SourceResolver());
  const auto runs = ExpandSuite(suite, SourceResolver());
  ASSERT_EQ(runs.size(), 2u * 2 * 1 * 2);
  EXPECT_EQ(runs[0].id, "fake_circle__lead2__fake__s1");
  EXPECT_EQ(runs[1].id, "fake_circle__lead2__fake__s2");
  EXPECT_EQ(runs[2].id, "fake_circle__slow__fake__s1");
  EXPECT_EQ(runs[7].id, "fake_square__slow__fake__s2");
  for (int i = 0; i < 8; ++i) EXPECT_EQ(runs[i].index, i);
  // Overrides and replacements are applied; the scenario's other settings are kept.
  EXPECT_DOUBLE_EQ(runs[0].scenario.duration_s, 3);
  EXPECT_DOUBLE_EQ(runs[0].scenario.control_rate_hz, 10);  // from the scenario
  EXPECT_DOUBLE_EQ(runs[0].scenario.plant_step_s, 0.01);   // from the scenario
  EXPECT_EQ(runs[2].scenario.controller.options.at("rate_limit_pa"), 800);
  EXPECT_EQ(runs[0].scenario.obstacles.size(), 1u);
  EXPECT_EQ(runs[1].scenario.seed, 2u);

  const auto shard2 = ShardOf(runs, 2, 3);
  ASSERT_EQ(shard2.size(), 3u);
  EXPECT_EQ(shard2[0].index, 1);
  EXPECT_EQ(shard2[1].index, 4);
  EXPECT_EQ(shard2[2].index, 7);
}

// A plant entry's `arm` changes the arm of that plant's runs only, for the plant and the
// controller's model alike; the runs of the other plants keep the scenario's; a missing file is
// named at the entry.
TEST(Suite, APlantEntrysArmReplacesTheScenariosArmForItsRunsOnly) {
  const auto dir = testing::TempDir("suite_arm");
  const std::string file = (dir / "s.yaml").string();
  const std::string scen = TestData("fake_circle.yaml");
  const std::string ideal = testing::SourceDir() + "/config/arms/sopra_ideal_valves.yaml";
  testing::WriteText(file, "scenarios: [" + scen + "]\nplants: [{type: fake, name: a, arm: " +
                               ideal + "}, {type: fake, name: b}]\n");
  const auto runs = ExpandSuite(LoadSuite(file, SourceResolver()), SourceResolver());
  ASSERT_EQ(runs.size(), 2u);
  const Scenario plain = LoadScenario(scen, SourceResolver());
  EXPECT_EQ(runs[0].scenario.arm_file, ideal);
  EXPECT_EQ(runs[1].scenario.arm_file, plain.arm_file);
  testing::WriteText(file, "scenarios: [" + scen + "]\nplants: [{type: fake, arm: nothere.yaml}]\n");
  try {
    LoadSuite(file, SourceResolver());
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), file);
    EXPECT_EQ(e.key(), "plants[0].arm");
    EXPECT_THAT(e.why(), HasSubstr("not found"));
  }
}

TEST(Suite, BadSuiteEntriesNameTheSuiteFile) {
  const auto dir = testing::TempDir("suite");
  const std::string file = (dir / "s.yaml").string();
  const std::string scen = TestData("fake_circle.yaml");
  testing::WriteText(file,
                     "scenarios: [" + scen + "]\ncontrollers: [{type: fake_tracker, rate: 3}]\n");
  try {
    ExpandSuite(LoadSuite(file, SourceResolver()), SourceResolver());
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), file);
    EXPECT_EQ(e.key(), "controllers[0].rate");
    EXPECT_THAT(e.why(), HasSubstr("unknown key"));
  }
  testing::WriteText(file, "scenarios: [" + scen + ", " + scen + "]\n");
  EXPECT_THROW(
      {
        try {
          ExpandSuite(LoadSuite(file, SourceResolver()), SourceResolver());
        } catch (const ConfigError& e) {
          EXPECT_THAT(e.why(), HasSubstr("share the id"));
          throw;
        }
      },
      ConfigError);
  testing::WriteText(file, "scenarios: [nothere.yaml]\n");
  EXPECT_THROW(LoadSuite(file, SourceResolver()), ConfigError);
  testing::WriteText(file, "scenarios: [" + scen + "]\nseeds: [1, x]\n");
  try {
    LoadSuite(file, SourceResolver());
    ADD_FAILURE();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "seeds[1]");
  }
}

TEST(JsonReader, YamlScalarsBecomeTypedJson) {
  const auto j = YamlToJson(YAML::Load("{a: 1, b: 2.5, c: true, d: text, e: '3', f: [1, x]}"));
  EXPECT_TRUE(j["a"].is_number_integer());
  EXPECT_TRUE(j["b"].is_number_float());
  EXPECT_TRUE(j["c"].is_boolean());
  EXPECT_TRUE(j["d"].is_string());
  EXPECT_TRUE(j["e"].is_string());
  EXPECT_EQ(j["f"][1], "x");
  EXPECT_EQ(YamlToJson(JsonToYaml(j)), j);
}

}  // namespace
}  // namespace softmpc
