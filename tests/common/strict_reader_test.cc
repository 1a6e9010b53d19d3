// Unit tests of the configuration core (common/): ConfigError's text, key paths, Bounds and the
// shared messages, and StrictReader (required keys, unknown keys, lists and 3-vectors at their
// full paths, IsValid messages at their key, deprecated spellings).
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <limits>
#include <string>

#include "common/config_error.h"
#include "common/strict_reader.h"

namespace softmpc {
namespace {

using ::testing::HasSubstr;

// The ConfigError the callable throws (a failure if it throws none).
template <typename F>
ConfigError Thrown(F f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no ConfigError";
  return ConfigError("", "", "");
}

TEST(ConfigCore, ConfigErrorTextAndKeyPaths) {
  EXPECT_STREQ(ConfigError("a.yaml", "valves.tau_s", "must be > 0").what(),
               "a.yaml: 'valves.tau_s': must be > 0");
  EXPECT_STREQ(ConfigError("a.yaml", "", "file not found").what(), "a.yaml: file not found");
  EXPECT_EQ(JoinKey("", "name"), "name");
  EXPECT_EQ(JoinKey(IndexKey("segments", 1), "mass_kg"), "segments[1].mass_kg");
}

TEST(ConfigCore, BoundsAndMessages) {
  EXPECT_EQ(Positive(10.0).Describe(), "in (0, 10]");
  EXPECT_EQ(Positive(10.0).Refusal(20), "expected a number in (0, 10], got 20");
  EXPECT_EQ(Positive().Refusal(0), "must be > 0, got 0");
  EXPECT_EQ(NonNegative().Refusal(-0.5), "must be >= 0, got -0.5");
  EXPECT_FALSE(Positive().Contains(std::numeric_limits<double>::quiet_NaN()));
  EXPECT_EQ(IntegerRefusal(0, 1, std::numeric_limits<int>::max()), "must be >= 1, got 0");
  EXPECT_EQ(IntegerRefusal(0, 1, 9), "expected an integer in [1, 9], got 0");
  EXPECT_EQ(UnknownKeyMessage({"b", "a"}), "unknown key (allowed: a, b)");
  // A key in another unit is pointed to its SI spelling; the longest suffix counts (N m/deg,
  // not deg); keys without a unit suffix and unrelated keys get no hint.
  EXPECT_EQ(UnknownKeyMessage("tau_ms", {"dead_time_s", "tau_s"}),
            "unknown key (allowed: dead_time_s, tau_s); keys carry their unit: write 'tau_s' (s), "
            "not 'tau_ms' (ms)");
  EXPECT_EQ(UnknownKeyMessage("tau", {"tau_s"}), "unknown key (allowed: tau_s)");
  EXPECT_EQ(UnknownKeyMessage("stiffness_nm_per_deg", {"stiffness_nm_per_rad"}),
            "unknown key (allowed: stiffness_nm_per_rad); keys carry their unit: write "
            "'stiffness_nm_per_rad' (N m/rad), not 'stiffness_nm_per_deg' (N m/deg)");
  EXPECT_EQ(UnknownKeyMessage("radius_M", {"radius_m"}), "unknown key (allowed: radius_m)");
  EXPECT_EQ(UnknownKeyMessage("tauu_ms", {"tau_s"}), "unknown key (allowed: tau_s)");
  EXPECT_EQ(UnknownKeyMessage("horizn", {"horizon", "period_s"}),
            "unknown key (allowed: horizon, period_s)");
  EXPECT_EQ(UnknownValueMessage("x", {"ipopt", "rti"}),
            "unknown value 'x' (expected one of: ipopt, rti)");
}

TEST(ConfigCore, ReaderNamesTheFullKeyPath) {
  const YAML::Node doc = YAML::Load(
      "solver: {type: osqp}\nsegments: [{mass_kg: 1}, {mass_kg: -1}]\n"
      "points: [[0, 0, 0], [0, x, 0]]\n");
  StrictReader r(doc, "f.yaml");
  ConfigError e = Thrown([&] {
    std::string type;
    r.Child("solver").ReadChoice("type", {"ipopt", "rti"}, &type);
  });
  EXPECT_EQ(e.key(), "solver.type");
  EXPECT_THAT(e.why(), HasSubstr("unknown value 'osqp'"));
  e = Thrown([&] {
    double m = 0;
    r.Entry("segments", 1).Require("mass_kg", &m, Positive());
  });
  EXPECT_EQ(e.key(), "segments[1].mass_kg");
  EXPECT_EQ(e.why(), "must be > 0, got -1");
  EXPECT_EQ(r.ListSize("segments", "a list"), 2u);
  e = Thrown([&] {
    std::vector<Eigen::Vector3d> points;
    r.Read("points", &points, "points");
  });
  EXPECT_EQ(e.key(), "points[1][1]");
  EXPECT_THAT(e.why(), HasSubstr("expected a number, got 'x'"));
  e = Thrown([&] {
    double v = 0;
    r.Require("missing_m", &v);
  });
  EXPECT_EQ(e.key(), "missing_m");
  EXPECT_EQ(e.why(), "missing required key");
  e = Thrown([&] { StrictReader(YAML::Load("[1, 2]"), "f.yaml", "valves"); });
  EXPECT_EQ(e.key(), "valves");
  EXPECT_EQ(e.why(), "expected a mapping");
}

TEST(ConfigCore, UnknownKeysListTheAllowedOnes) {
  StrictReader r(YAML::Load("tau_s: 1\ntau: 2\n"), "f.yaml", "valves");
  double tau = 0, dead = 0;
  r.Read("tau_s", &tau);
  r.Read("dead_time_s", &dead);
  ConfigError e = Thrown([&] { r.Finish(); });
  EXPECT_EQ(e.key(), "valves.tau");
  EXPECT_EQ(e.why(), "unknown key (allowed: dead_time_s, tau_s)");
  StrictReader a(YAML::Load("lenght_m: 1\n"), "f.yaml", "segments[0]");
  e = Thrown([&] { a.Allow({"length_m", "mass_kg"}); });
  EXPECT_EQ(e.key(), "segments[0].lenght_m");
  EXPECT_EQ(e.why(), "unknown key (allowed: length_m, mass_kg)");
}

TEST(ConfigCore, InvalidMessagesAtTheKeyTheyName) {
  StrictReader r(YAML::Load("tau_s: 0\n"), "f.yaml", "valves");
  double tau = 1;
  r.Read("tau_s", &tau);
  ConfigError e = Thrown([&] { r.Invalid("tau_s must be > 0"); });
  EXPECT_EQ(e.key(), "valves.tau_s");
  EXPECT_EQ(e.why(), "must be > 0");
  // A word that is not a key this reader read: the whole message, at the mapping.
  e = Thrown([&] { r.Invalid("scales must be <= 100"); });
  EXPECT_EQ(e.key(), "valves");
  EXPECT_EQ(e.why(), "scales must be <= 100");
  e = Thrown([] { ThrowInvalid("c.yaml", "tube weights must be > 0"); });
  EXPECT_EQ(e.key(), "<options>");
  e = Thrown([] { ThrowInvalid("c.yaml", "obstacles.radii_m must be >= 0"); });
  EXPECT_EQ(e.key(), "obstacles.radii_m");
}

// The facility for renaming keys: the old spelling is still read, with one warning line.
TEST(ConfigCore, DeprecatedSpellingIsReadWithAWarning) {
  {
    StrictReader r(YAML::Load("tau: 0.5\n"), "f.yaml", "valves");
    double tau = 0;
    ::testing::internal::CaptureStderr();
    r.Read("tau_s", DeprecatedAlias{"tau"}, &tau, Positive(10.0));
    const std::string warning = ::testing::internal::GetCapturedStderr();
    EXPECT_EQ(tau, 0.5);
    EXPECT_EQ(warning, "softmpc: warning: f.yaml: 'valves.tau' is deprecated, write 'tau_s'\n");
    EXPECT_NO_THROW(r.Finish());
  }
  {
    StrictReader r(YAML::Load("tau_s: 0.25\n"), "f.yaml");
    double tau = 0;
    ::testing::internal::CaptureStderr();
    r.Read("tau_s", DeprecatedAlias{"tau"}, &tau);
    EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
    EXPECT_EQ(tau, 0.25);
  }
  {
    // Errors name the spelling the file used; the allowed list shows the new one only.
    StrictReader r(YAML::Load("tau: -1\n"), "f.yaml");
    double tau = 0;
    ::testing::internal::CaptureStderr();
    ConfigError e = Thrown([&] { r.Read("tau_s", DeprecatedAlias{"tau"}, &tau, Positive(10.0)); });
    ::testing::internal::GetCapturedStderr();
    EXPECT_EQ(e.key(), "tau");
    EXPECT_THAT(e.why(), HasSubstr("in (0, 10]"));
  }
  {
    StrictReader r(YAML::Load("tau: 1\ntau_s: 2\nx: 3\n"), "f.yaml");
    double tau = 0;
    ConfigError e = Thrown([&] { r.Read("tau_s", DeprecatedAlias{"tau"}, &tau); });
    EXPECT_EQ(e.key(), "tau");
    EXPECT_THAT(e.why(), HasSubstr("not both"));
  }
  {
    StrictReader r(YAML::Load("tau: 1\nx: 3\n"), "f.yaml");
    double tau = 0;
    ::testing::internal::CaptureStderr();
    r.Read("tau_s", DeprecatedAlias{"tau"}, &tau);
    ::testing::internal::GetCapturedStderr();
    ConfigError e = Thrown([&] { r.Finish(); });
    EXPECT_EQ(e.key(), "x");
    EXPECT_EQ(e.why(), "unknown key (allowed: tau_s)");
  }
}

}  // namespace
}  // namespace softmpc
