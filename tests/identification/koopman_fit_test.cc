// The Koopman model's EDMD fit (identification/koopman_fit.h): on data of a known linear system
// whose state is in the dictionary it recovers the system to rounding (1e-8), with or without
// extra observables; the model file round-trips exactly; resampling keeps a log's grid values.
#include "identification/koopman_fit.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>
#include <set>
#include <yaml-cpp/yaml.h>

#include "../common/koopman_fixtures.h"
#include "identification/log.h"
#include "model/koopman_model.h"

namespace softmpc {
namespace {

using testing::LinearPlant;

TEST(KoopmanFit, EdmdRecoversAKnownLinearSystem) {
  const LinearPlant plant = LinearPlant::Make(4, 4);
  const KoopmanDictionary d = LinearPlant::StateDictionary(4, 4, false);
  const KoopmanSnapshots s = plant.Snapshots(d, 400, 7);
  const KoopmanModel m = FitKoopman(d, s, 0.0, 0.1);
  EXPECT_LT((m.A - plant.A).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((m.B - plant.B).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((m.C - plant.C).cwiseAbs().maxCoeff(), 1e-8);
}

// With a constant and RBF features in the dictionary the q rows still hold exactly the system
// (the extra observables get zero weight). Delays of an exactly linear system are collinear
// with q (q_k = A q_{k−1} + B u_{k−1}), so they are checked with a ridge: their shift rows are
// exact.
TEST(KoopmanFit, EdmdRecoversTheSystemInsideALargerDictionary) {
  const LinearPlant plant = LinearPlant::Make(4, 4);
  KoopmanFitOptions o;
  o.features = "rbf";
  o.rbf_centres = 6;
  o.delays = 0;
  o.pressures = false;
  Eigen::MatrixXd qs = Eigen::MatrixXd::Random(50, 4) * 0.2;
  const KoopmanDictionary d = MakeKoopmanDictionary(4, 4, o, qs);
  const KoopmanSnapshots s = plant.Snapshots(d, 600, 3);
  const KoopmanModel m = FitKoopman(d, s, 0.0, 0.1);
  const int q = d.q_index(), nz = d.size();
  EXPECT_LT((m.A.block(q, q, 4, 4) - plant.A).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((m.B.middleRows(q, 4) - plant.B).cwiseAbs().maxCoeff(), 1e-8);
  Eigen::MatrixXd rest = m.A.middleRows(q, 4);
  rest.block(0, q, 4, 4).setZero();
  EXPECT_LT(rest.cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_EQ(m.A(0, 0), 1.0);
  EXPECT_EQ(m.A.row(0).tail(nz - 1).cwiseAbs().maxCoeff(), 0.0);
  // A ridge moves the fit away from the truth (so the tolerance above means something).
  const KoopmanModel r = FitKoopman(d, s, 1e-2, 0.1);
  EXPECT_GT((r.A.block(q, q, 4, 4) - plant.A).cwiseAbs().maxCoeff(), 1e-6);
  o.delays = 2;
  const KoopmanDictionary dd = MakeKoopmanDictionary(4, 4, o, qs);
  const KoopmanModel md = FitKoopman(dd, plant.Snapshots(dd, 600, 3), 1e-6, 0.1);
  EXPECT_EQ(md.A.block(dd.delay_q_index(0), q, 4, 4), Eigen::MatrixXd::Identity(4, 4));
  EXPECT_EQ(md.A.block(dd.delay_q_index(1), dd.delay_q_index(0), 4, 4),
            Eigen::MatrixXd::Identity(4, 4));
  EXPECT_EQ(md.B.middleRows(dd.delay_u_index(0), 4), Eigen::MatrixXd::Identity(4, 4));
  EXPECT_EQ(md.A.block(dd.delay_u_index(1), dd.delay_u_index(0), 4, 4),
            Eigen::MatrixXd::Identity(4, 4));
  EXPECT_EQ(md.A.row(dd.delay_u_index(0)).cwiseAbs().sum(), 0.0);
}

TEST(KoopmanFit, TheModelFileRoundTripsExactly) {
  const LinearPlant plant = LinearPlant::Make(4, 4);
  KoopmanFitOptions o;
  o.features = "polynomial";
  o.degree = 3;
  const KoopmanDictionary d = MakeKoopmanDictionary(4, 4, o, Eigen::MatrixXd::Random(40, 4));
  KoopmanModel m = FitKoopman(d, plant.Snapshots(d, 800, 5), 1e-8, 0.05);
  m.provenance_yaml = "logs: [\"a.csv\"]\nseeds: []\n";
  const std::string file = (std::filesystem::temp_directory_path() / "koopman_round_trip.yaml").string();
  SaveKoopmanModel(m, file);
  const KoopmanModel l = LoadKoopmanModel(file);
  EXPECT_EQ(l.A, m.A);
  EXPECT_EQ(l.B, m.B);
  EXPECT_EQ(l.C, m.C);
  EXPECT_EQ(l.dt_s, m.dt_s);
  EXPECT_EQ(l.dictionary.monomials, m.dictionary.monomials);
  EXPECT_EQ(l.dictionary.q_scale, m.dictionary.q_scale);
  EXPECT_NE(l.provenance_yaml.find("a.csv"), std::string::npos);
}

// A log sampled on the model's grid resamples to itself; a command is held over its interval.
TEST(KoopmanFit, ResamplingOnTheLogsOwnGridKeepsItsValues) {
  const ArmModel arm = testing::ShippedArm("sopra.yaml");
  TimeSeriesLog log;
  log.source = "grid";
  const int n = 20;
  log.time = Eigen::VectorXd::LinSpaced(n, 0.0, 0.1 * (n - 1));
  log.q = Eigen::MatrixXd::Random(n, arm.nq());
  log.p_cmd = (Eigen::MatrixXd::Random(n, arm.num_chambers()).array() + 1.0) * 1e4;
  log.p_meas = log.p_cmd;
  log.piece_starts = {0};
  const auto tracks = ResampleLog(arm, log, 0.1, 0.2);
  ASSERT_EQ(tracks.size(), 1u);
  ASSERT_EQ(tracks[0].q.rows(), n);
  EXPECT_LT((tracks[0].q - log.q).cwiseAbs().maxCoeff(), 1e-12);
  Eigen::VectorXd u(arm.nu());
  ChamberToPseudo(arm, log.p_cmd.row(7).transpose(), u);
  EXPECT_LT((tracks[0].command.row(7).transpose() - u).cwiseAbs().maxCoeff(), 1e-9);
}

// The shipped model (config/koopman/sopra.yaml, config/controllers/koopman_mpc.yaml's) records
// its fit: the fit split of identification/README.md, disjoint from the held-out logs it was
// scored on.
TEST(KoopmanFit, TheShippedModelWasFittedOnTheFitLogsOnly) {
  const KoopmanModel m = LoadKoopmanModel(std::string(SOFTMPC_SOURCE_DIR) + "/config/koopman/sopra.yaml");
  const YAML::Node prov = YAML::Load(m.provenance_yaml);
  const std::set<std::string> fit = testing::ProvenanceFileNames(prov["logs"]),
                              held = testing::ProvenanceFileNames(prov["validate"]);
  EXPECT_EQ(fit, testing::SopraFitLogs());
  EXPECT_EQ(held, testing::SopraHeldOutLogs());
  for (const auto& h : held) EXPECT_EQ(fit.count(h), 0u) << h;
  EXPECT_NEAR(m.dt_s, 1.0 / 15.0, 1e-12);
}

// Leave-one-log-out selection on three excitation logs of the CVODE plant (data/excitation):
// every candidate's score is the pooled RMSE of its folds computed by hand, the chosen one is the
// lowest eligible, a candidate a fold cannot fit is not eligible and says why.
TEST(KoopmanFit, CrossValidationScoresEachCandidateOnTheLogItLeftOut) {
  const ArmModel arm = testing::ShippedArm("sopra.yaml");
  std::vector<TimeSeriesLog> logs;
  for (const char* f : {"cvode_nominal_multisine_s101.csv", "cvode_nominal_steps_s102.csv",
                        "cvode_nominal_chirp_s103.csv"})
    logs.push_back(ReadLog(std::string(SOFTMPC_SOURCE_DIR) + "/data/excitation/" + f));
  KoopmanSelectionOptions sel;
  sel.method = "cv";
  KoopmanFitOptions none, rbf, too_big;
  none.features = "none";
  rbf.rbf_centres = 10;
  too_big.rbf_centres = 10000;  // more regressors than a fold's snapshots
  sel.candidates = {{"none", none}, {"rbf", rbf}, {"too big", too_big}};
  const KoopmanSelection out = SelectKoopmanOptions(arm, logs, sel);
  ASSERT_EQ(out.scores.size(), 3u);
  for (int c = 0; c < 2; ++c) {
    double ss = 0;
    long n = 0;
    for (int i = 0; i < 3; ++i) {
      std::vector<TimeSeriesLog> fit;
      for (int j = 0; j < 3; ++j)
        if (j != i) fit.push_back(logs[j]);
      const KoopmanModel m = FitKoopmanToLogs(arm, fit, sel.candidates[c].options);
      const KoopmanPredictionError e =
          KoopmanMultiStepError(arm, m, {logs[i]}, sel.horizon_s, sel.stride_s, 0.2);
      ss += e.rmse_rad * e.rmse_rad * e.samples;
      n += e.samples;
    }
    EXPECT_NEAR(out.scores[c].rmse_rad, std::sqrt(ss / n), 1e-12 * std::sqrt(ss / n)) << c;
    EXPECT_TRUE(out.scores[c].eligible) << c;
  }
  EXPECT_FALSE(out.scores[2].eligible);
  EXPECT_NE(out.scores[2].failure.find("fold 0"), std::string::npos) << out.scores[2].failure;
  EXPECT_EQ(out.chosen, out.scores[0].rmse_rad < out.scores[1].rmse_rad ? 0 : 1);
  EXPECT_EQ(out.logs.size(), 3u);
  EXPECT_THROW(SelectKoopmanOptions(arm, {logs[0]}, sel), std::invalid_argument);
}

// The shipped options file's selection loads (cv over its candidates); a candidate may set only
// the keys that shape the model (not the period), and a bad one is refused naming its key.
TEST(KoopmanFit, TheSelectionOptionsLoadAndRefuseKeysOutsideTheDictionary) {
  const std::string file = std::string(SOFTMPC_SOURCE_DIR) + "/config/identification/koopman.yaml";
  KoopmanFitOptions o;
  KoopmanSelectionOptions sel;
  LoadKoopmanFitOptions(YAML::LoadFile(file), file, &o, &sel);
  EXPECT_EQ(sel.method, "cv");
  ASSERT_GE(sel.candidates.size(), 2u);
  EXPECT_EQ(sel.candidates[0].options.features, "none");
  EXPECT_NEAR(sel.candidates[0].options.dt_s, o.dt_s, 0);  // the base's period
  for (const auto& [text, key] : std::vector<std::pair<std::string, std::string>>{
           {"selection: {method: cv, candidates: [{dt_s: 0.1}]}", "selection.candidates[0].dt_s"},
           {"selection: {method: cv, candidates: [{delays: -1}]}", "selection.candidates[0].delays"},
           {"selection: {method: cv, candidates: []}", "selection"}}) {
    KoopmanFitOptions o2;
    try {
      LoadKoopmanFitOptions(YAML::Load(text), "t.yaml", &o2, &sel);
      ADD_FAILURE() << "accepted: " << text;
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace softmpc
