#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>

#include "model/arm_model.h"
#include "tests/model/test_arms.h"

namespace softmpc {
namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

class LoaderTest : public ::testing::Test {
 protected:
  std::filesystem::path Write(const std::string& text) {
    auto dir = std::filesystem::temp_directory_path() / ("softmpc_loader_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    auto path = dir / (std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + ".yaml");
    std::ofstream(path) << text;
    return path;
  }
  // Edits the shipped SoPrA file (first occurrence of `from` → `to`), loads it and returns the
  // ConfigError it raises.
  ConfigError Fail(const std::string& from, const std::string& to) {
    std::string text = ReadFile(testing::SopraPath());
    const auto pos = text.find(from);
    EXPECT_NE(pos, std::string::npos) << from;
    text.replace(pos, from.size(), to);
    const auto path = Write(text);
    try {
      LoadArmParams(path);
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.file(), path.string());
      EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos);
      return e;
    }
    ADD_FAILURE() << "no error for " << to;
    return ConfigError("", "", "");
  }
};

TEST_F(LoaderTest, ShippedSopraHasDesignValues) {
  ArmParams p = LoadArmParams(testing::SopraPath());
  ASSERT_EQ(p.segments.size(), 2u);
  EXPECT_DOUBLE_EQ(p.p_max_pa, 65000.0);
  EXPECT_DOUBLE_EQ(p.segments[0].stiffness_nm_per_rad, 0.1263);
  EXPECT_DOUBLE_EQ(p.segments[1].actuation_gain_nm_per_pa, 1.415e-6);
  EXPECT_DOUBLE_EQ(p.segments[1].connector_mass_kg, 0.023);
  ASSERT_EQ(p.valves.size(), 6u);
  EXPECT_DOUBLE_EQ(p.valves[5].dead_time_s, 0.04);
}

// config/arms/sopra_ideal_valves.yaml is sopra.yaml with ideal valves and nothing else: with
// the valves and the name put back, both write the same file.
TEST_F(LoaderTest, IdealValveArmIsSopraWithIdealValves) {
  const ArmParams sopra = LoadArmParams(testing::SopraPath());
  ArmParams ideal = LoadArmParams(SOFTMPC_SOURCE_DIR "/config/arms/sopra_ideal_valves.yaml");
  ASSERT_EQ(ideal.valves.size(), sopra.valves.size());
  for (const auto& v : ideal.valves) {
    EXPECT_LE(v.tau_s, 1e-3);
    EXPECT_EQ(v.dead_time_s, 0.0);
  }
  ideal.valves = sopra.valves;
  ideal.name = sopra.name;
  const auto a = Write("");
  const auto b = a.parent_path() / "ideal_as_sopra.yaml";
  SaveArmParams(sopra, a);
  SaveArmParams(ideal, b);
  EXPECT_EQ(ReadFile(a.string()), ReadFile(b.string()));
}

// The underactuated arm is SoPrA with each segment split in two sections, nothing else.
TEST_F(LoaderTest, UnderactuatedArmIsSopraInTwoSectionsPerSegment) {
  ArmParams sopra = LoadArmParams(testing::SopraPath());
  ArmParams split = LoadArmParams(SOFTMPC_SOURCE_DIR "/config/arms/sopra_underactuated.yaml");
  for (auto& s : sopra.segments) s.sections = 2;
  split.name = sopra.name;
  const auto a = Write("");
  const auto b = a.parent_path() / "split_as_sopra.yaml";
  SaveArmParams(sopra, a);
  SaveArmParams(split, b);
  EXPECT_EQ(ReadFile(a.string()), ReadFile(b.string()));
}

TEST_F(LoaderTest, MissingKey) {
  ConfigError e = Fail("    mass_kg: 0.082\n", "");
  EXPECT_EQ(e.key(), "segments[1].mass_kg");
  EXPECT_NE(e.why().find("missing"), std::string::npos);
}

TEST_F(LoaderTest, WrongType) {
  ConfigError e = Fail("stiffness_nm_per_rad: 0.1263", "stiffness_nm_per_rad: stiff");
  EXPECT_EQ(e.key(), "segments[0].stiffness_nm_per_rad");
  EXPECT_NE(e.why().find("number"), std::string::npos);
  ConfigError e2 = Fail("sections: 1", "sections: 1.5");
  EXPECT_EQ(e2.key(), "segments[0].sections");
}

TEST_F(LoaderTest, NonPositiveValues) {
  EXPECT_EQ(Fail("length_m: 0.125", "length_m: 0").key(), "segments[0].length_m");
  EXPECT_EQ(Fail("mass_kg: 0.160", "mass_kg: -0.1").key(), "segments[0].mass_kg");
  EXPECT_EQ(Fail("stiffness_nm_per_rad: 0.0737", "stiffness_nm_per_rad: 0").key(),
            "segments[1].stiffness_nm_per_rad");
  EXPECT_EQ(Fail("p_max_pa: 65000.0", "p_max_pa: -5").key(), "p_max_pa");
  EXPECT_NE(Fail("p_max_pa: 65000.0", "p_max_pa: 0").why().find("> 0"), std::string::npos);
}

TEST_F(LoaderTest, UnknownKeyIsATypo) {
  ConfigError e = Fail("damping_nms_per_rad: 0.0217", "dampng_Nms_per_rad: 0.0217");
  EXPECT_EQ(e.key(), "segments[0].dampng_Nms_per_rad");
  EXPECT_NE(e.why().find("unknown key"), std::string::npos);
  EXPECT_EQ(Fail("gravity_mps2: 9.81", "gravity_mps2: 9.81\ngravty: 1").key(), "gravty");
}

TEST_F(LoaderTest, BadValveListAndMissingFile) {
  EXPECT_EQ(Fail("tau_s: 0.06", "tau_s: [0.06, 0.06]").key(), "valves.tau_s");
  EXPECT_THROW(LoadArmParams("/nonexistent/arm.yaml"), ConfigError);
  ConfigError e = Fail("name: sopra", "name: [unclosed");
  EXPECT_NE(std::string(e.what()).find("YAML"), std::string::npos);
}

TEST_F(LoaderTest, SaveThenLoadIsExact) {
  ArmParams p = LoadArmParams(testing::SopraPath());
  p.segments[0].sections = 3;
  p.valves[4].tau_s = 0.0712345678901234;
  p.segments[1].chamber_directions(0, 1) = -0.47;
  const auto path = Write("");
  SaveArmParams(p, path);
  ArmParams q = LoadArmParams(path);
  EXPECT_EQ(q.segments[0].sections, 3);
  EXPECT_EQ(q.valves[4].tau_s, p.valves[4].tau_s);
  EXPECT_EQ(q.segments[1].chamber_directions, p.segments[1].chamber_directions);
  EXPECT_EQ(q.segments[1].stiffness_nm_per_rad, p.segments[1].stiffness_nm_per_rad);
}

// The unit suffixes are lower case (p_max_pa, stiffness_nm_per_rad, ...); the spellings of the
// previous release still load, to the same values, with a warning naming the key; both at once
// is an error at the old key.
TEST_F(LoaderTest, PreviousReleasesKeySpellingsLoadTheSameWithAWarning) {
  std::string text = ReadFile(testing::SopraPath());
  for (const auto& [now, before] : std::vector<std::pair<std::string, std::string>>{
           {"p_max_pa:", "p_max_Pa:"},
           {"stiffness_nm_per_rad:", "stiffness_Nm_per_rad:"},
           {"damping_nms_per_rad:", "damping_Nms_per_rad:"},
           {"actuation_gain_nm_per_pa:", "actuation_gain_Nm_per_Pa:"}}) {
    std::size_t pos = 0, n = 0;
    while ((pos = text.find(now, pos)) != std::string::npos) {
      text.replace(pos, now.size(), before);
      ++n;
    }
    EXPECT_GT(n, 0u) << now;
  }
  const auto path = Write(text);
  ::testing::internal::CaptureStderr();
  const ArmParams old_spelling = LoadArmParams(path);
  const std::string warnings = ::testing::internal::GetCapturedStderr();
  const ArmParams shipped = LoadArmParams(testing::SopraPath());
  EXPECT_EQ(old_spelling.p_max_pa, shipped.p_max_pa);
  for (std::size_t i = 0; i < shipped.segments.size(); ++i) {
    EXPECT_EQ(old_spelling.segments[i].stiffness_nm_per_rad, shipped.segments[i].stiffness_nm_per_rad);
    EXPECT_EQ(old_spelling.segments[i].damping_nms_per_rad, shipped.segments[i].damping_nms_per_rad);
    EXPECT_EQ(old_spelling.segments[i].actuation_gain_nm_per_pa,
              shipped.segments[i].actuation_gain_nm_per_pa);
  }
  EXPECT_NE(warnings.find("'p_max_Pa' is deprecated, write 'p_max_pa'"), std::string::npos)
      << warnings;
  EXPECT_NE(warnings.find("'segments[0].stiffness_Nm_per_rad' is deprecated"), std::string::npos)
      << warnings;
  const ConfigError both = Fail("p_max_pa:", "p_max_Pa: 60000\np_max_pa:");
  EXPECT_EQ(both.key(), "p_max_Pa");
}

TEST_F(LoaderTest, AnyNumberOfSegmentsAndSections) {
  ArmModel m = testing::MakeArm(5, 4);
  EXPECT_EQ(m.nq(), 40);
  EXPECT_EQ(m.nu(), 10);
  EXPECT_EQ(m.num_chambers(), 15);
  // K: S·k_s per section
  EXPECT_DOUBLE_EQ(m.K()(0, 0), 4 * 0.1263);
  EXPECT_DOUBLE_EQ(m.A()(2 * 4, 2), 1.415e-6);  // first section of segment 1, u_1x
}

}  // namespace
}  // namespace softmpc
