// The figure learned's claims (reports/paper.h) and its fit/evaluation disjointness check
// (reports/learned.h), computed on constructed runs whose models' fit logs are temp files with
// excitation records: runs built to pass, and the ways each claim must fail.
#include "reports/learned.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "reports/paper.h"

namespace softmpc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const fs::path& Dir() {
  static const fs::path dir = [] {
    // One per process: ctest runs each test in its own process, side by side.
    const fs::path d =
        fs::temp_directory_path() / ("softmpc_learned_test_" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

// An excitation log (its content is not read) with its record, unless plant_name is empty.
std::string Excitation(const std::string& name, const std::string& plant_name, long long seed) {
  const std::string log = (Dir() / (name + ".csv")).string();
  std::ofstream(log) << "time_s\n0\n";
  if (!plant_name.empty()) {
    ExcitationRecord x;
    x.plant_name = plant_name;
    x.plant = "cvode";
    x.kind = "multisine";
    x.seed = seed;
    x.duration_s = 40;
    x.sample_time_s = 0.02;
    WriteExcitationRecord(x, log);
  }
  return log;
}

// A model file of `kind` recording fit.logs and fit.validate.
std::string Model(const std::string& name, const std::string& kind,
                  const std::vector<std::string>& logs, const std::vector<std::string>& validate) {
  const std::string file = (Dir() / (name + ".yaml")).string();
  std::ofstream f(file);
  f << kind << ":\n  nq: 4\n  fit:\n    logs:\n";
  for (const auto& l : logs) f << "      - \"" << l << "\"\n";
  if (logs.empty()) f << "      []\n";
  f << "    validate:\n";
  for (const auto& l : validate) f << "      - \"" << l << "\"\n";
  if (validate.empty()) f << "      []\n";
  return file;
}

RunRecord Run(const std::string& scenario, const std::string& controller, const std::string& plant,
              double rmse_m, const std::string& model_kind = "", const std::string& model = "") {
  RunRecord r;
  r.scenario.name = scenario;
  r.scenario.controller.name = controller;
  r.scenario.plant.name = plant;
  r.scenario.seed = 1;
  if (!model.empty()) r.scenario.controller.options = {{"model", {{model_kind, model}}}};
  r.id = scenario + "__" + controller + "__" + plant + "__s1";
  r.metrics.rmse_m = rmse_m;
  r.metrics.path_ratio = 1.0;
  r.metrics.solve_ms_p99 = 1.0;
  return r;
}

// The runs of one scenario on a matched (cvode_nominal) and a mismatched (bullet) plant, the
// residual MPC's RMSE the given multiples of the physics MPC's, each plant's models fitted on
// two good excitation logs of that plant unless `models` says otherwise.
struct Case {
  double matched_ratio = 1.0, mismatched_ratio = 0.8;
  std::string residual_nominal, koopman_nominal, residual_bullet, koopman_bullet;
};

std::vector<RunRecord> Runs(Case c) {
  const std::string n1 = Excitation("nom_ms", "cvode_nominal", 101);
  const std::string n2 = Excitation("nom_st", "cvode_nominal", 102);
  const std::string nv = Excitation("nom_ch", "cvode_nominal", 103);
  const std::string b1 = Excitation("bul_ms", "bullet", 101);
  const std::string b2 = Excitation("bul_st", "bullet", 102);
  if (c.residual_nominal.empty()) c.residual_nominal = Model("nom_res", "residual", {n1, n2}, {nv});
  if (c.koopman_nominal.empty()) c.koopman_nominal = Model("nom_koop", "koopman", {n1, n2}, {nv});
  if (c.residual_bullet.empty()) c.residual_bullet = Model("bul_res", "residual", {b1, b2}, {});
  if (c.koopman_bullet.empty()) c.koopman_bullet = Model("bul_koop", "koopman", {b1, b2}, {});
  std::vector<RunRecord> runs;
  for (const auto& [plant, ratio, res, koop] :
       std::vector<std::tuple<std::string, double, std::string, std::string>>{
           {"cvode_nominal", c.matched_ratio, c.residual_nominal, c.koopman_nominal},
           {"bullet", c.mismatched_ratio, c.residual_bullet, c.koopman_bullet}}) {
    runs.push_back(Run("circle", "robust_mpc", plant, 0.010));
    runs.push_back(Run("circle", "residual_mpc", plant, 0.010 * ratio, "residual", res));
    runs.push_back(Run("circle", "koopman_mpc", plant, 0.050, "koopman", koop));
    runs.push_back(Run("circle", "quasi_static", plant, 0.030));
  }
  return runs;
}

const ClaimCheck& Claim(const std::vector<ClaimCheck>& claims, const std::string& plant,
                        const std::string& text) {
  for (const auto& c : claims)
    if (c.plant == plant && c.claim.find(text) != std::string::npos) return c;
  throw std::runtime_error("no claim '" + text + "' on " + plant);
}

TEST(Learned, ClaimsPassOnRunsBuiltToPass) {
  const auto claims = CheckClaims("learned", Runs({}));
  const ClaimCheck& matched = Claim(claims, "cvode_nominal", "never worse");
  EXPECT_TRUE(matched.pass);
  EXPECT_DOUBLE_EQ(matched.value, 1.0);
  EXPECT_DOUBLE_EQ(matched.limit, 1.02);
  const ClaimCheck& mismatch = Claim(claims, "bullet", "better");
  EXPECT_TRUE(mismatch.pass);
  EXPECT_NEAR(mismatch.value, 0.8, 1e-12);
  for (const std::string plant : {"cvode_nominal", "bullet"}) {
    const ClaimCheck& d = Claim(claims, plant, "disjoint");
    EXPECT_TRUE(d.pass) << plant;
    EXPECT_EQ(d.value, 0) << plant;
  }
}

TEST(Learned, TheResidualClaimsFailWhenTheResidualMpcTracksWorse) {
  Case c;
  c.matched_ratio = 1.03;    // worse than the 2 % a residual of ~0 may cost
  c.mismatched_ratio = 1.0001;  // not better under mismatch
  const auto claims = CheckClaims("learned", Runs(c));
  EXPECT_FALSE(Claim(claims, "cvode_nominal", "never worse").pass);
  EXPECT_FALSE(Claim(claims, "bullet", "better").pass);
  // A missing residual run makes the claim inapplicable, not passed.
  std::vector<RunRecord> runs = Runs({});
  runs.erase(runs.begin() + 5);  // bullet residual_mpc
  const ClaimCheck& m = Claim(CheckClaims("learned", runs), "bullet", "better");
  EXPECT_FALSE(m.applicable);
  EXPECT_FALSE(m.pass);
}

// Every way fit data can overlap or not be excitation runs of the plant is refused by name.
TEST(Learned, TheDisjointnessCheckRefusesOverlappingOrForeignFitData) {
  const std::string n1 = Excitation("nom_ms", "cvode_nominal", 101);
  const std::string other_plant = Excitation("bul_for_nom", "bullet", 104);
  const std::string eval_seed = Excitation("nom_seed1", "cvode_nominal", 1);
  const std::string unrecorded = Excitation("nom_norecord", "", 0);
  const std::string missing = (Dir() / "nowhere.csv").string();
  const std::vector<std::pair<std::string, std::string>> bad = {
      {Model("b1", "residual", {n1, other_plant}, {}), "excitation of plant 'bullet'"},
      {Model("b2", "residual", {n1, eval_seed}, {}), "has seed 1, a seed of the evaluation"},
      {Model("b3", "residual", {n1, unrecorded}, {}), "not a recorded excitation run"},
      {Model("b4", "residual", {n1, missing}, {}), "is missing"},
      {Model("b5", "residual", {n1}, {n1}), "also one the model was scored on"},
      {Model("b6", "residual", {}, {}), "records no fit logs"},
      {(Dir() / "no_model.yaml").string(), "unreadable"},
  };
  for (const auto& [model, why] : bad) {
    Case c;
    c.residual_nominal = model;
    const auto runs = Runs(c);
    const auto fits = LearnedFits(runs);
    bool found = false;
    for (const auto& f : fits) {
      if (f.plant != "cvode_nominal" || f.kind != "residual") continue;
      ASSERT_FALSE(f.problems.empty()) << why;
      EXPECT_THAT(f.problems.front(), HasSubstr(why));
      found = true;
    }
    EXPECT_TRUE(found) << why;
    const auto claims = CheckClaims("learned", runs);
    EXPECT_FALSE(Claim(claims, "cvode_nominal", "disjoint").pass) << why;
    EXPECT_TRUE(Claim(claims, "bullet", "disjoint").pass) << why;  // the other plant's are fine
  }
  // A fit log an evaluation run starts from.
  std::vector<RunRecord> runs = Runs({});
  runs[0].scenario.initial_log = n1;
  const auto claims = CheckClaims("learned", runs);
  const ClaimCheck& d = Claim(claims, "cvode_nominal", "disjoint");
  EXPECT_FALSE(d.pass);
  EXPECT_EQ(d.value, 2);  // the residual's and the Koopman model's use of it
  EXPECT_THAT(FigureNumbers("learned", runs), HasSubstr("is where an evaluation run starts"));
}

// The numbers: the table, where the Koopman MPC wins and loses, and every fit's files and seeds.
TEST(Learned, TheNumbersListTheTableTheKoopmanComparisonAndTheFits) {
  const std::string md = FigureNumbers("learned", Runs({}));
  EXPECT_THAT(md, HasSubstr("| circle | bullet | 10.00 / 1.00 / 1.00 | 8.00 / 1.00 / 1.00 |"));
  EXPECT_THAT(md, HasSubstr("Where koopman_mpc tracks better than robust_mpc (RMSE):\n\n- nowhere"));
  EXPECT_THAT(md, HasSubstr("- circle on bullet: koopman_mpc 50.00 mm, robust_mpc 10.00 mm"));
  EXPECT_THAT(md, HasSubstr("bul_ms.csv (multisine on bullet, seed 101, 40 s)"));
  const std::string csv = FormatLearnedFitsCsv(LearnedFits(Runs({})));
  EXPECT_THAT(csv, HasSubstr("\"bullet\",\"residual_mpc\",residual,"));
  EXPECT_THAT(csv, HasSubstr(",\"cvode_nominal\",\"multisine\",102,40,\"\"\n"));
}

TEST(Learned, AnExcitationRecordReadsBackAndAMalformedOneIsRefused) {
  const std::string log = Excitation("round_trip", "twin", 7);
  const ExcitationRecord x = ReadExcitationRecord(ExcitationRecordFile(log));
  EXPECT_EQ(x.plant_name, "twin");
  EXPECT_EQ(x.seed, 7);
  EXPECT_EQ(x.kind, "multisine");
  EXPECT_DOUBLE_EQ(x.sample_time_s, 0.02);
  EXPECT_EQ(ExcitationRecordFile("a/b.csv"), "a/b.excitation.yaml");
  const std::string bad = (Dir() / "bad.excitation.yaml").string();
  std::ofstream(bad) << "excitation: {plant_name: x, plant: cvode, kind: steps}\n";
  EXPECT_THROW(ReadExcitationRecord(bad), std::runtime_error);
}

}  // namespace
}  // namespace softmpc
