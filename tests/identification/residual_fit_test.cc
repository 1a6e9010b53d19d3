// The learned residual's fit (identification/residual_fit.h): on data generated from a known
// added force it recovers that force within its stated error (std_nm) on fresh samples, both
// from direct samples and through the whole pipeline (a simulated arm with the force, its log,
// the equation-error samples); the simulation adds the residual as the generalised force it is.
#include "identification/residual_fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <set>
#include <yaml-cpp/yaml.h>

#include "common/config_error.h"

#include "../common/arm_fixtures.h"
#include "../common/koopman_fixtures.h"
#include "identification/excitation.h"
#include "identification/simulation.h"
#include "model/actuation.h"
#include "model/arm_data.h"

namespace softmpc {
namespace {

Eigen::VectorXd Uniform(std::mt19937_64& rng, int n, double lo, double hi) {
  std::uniform_real_distribution<double> d(lo, hi);
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v[i] = d(rng);
  return v;
}

// A known force of (q, q̇, u), smooth and not polynomial: a nonlinear spring, a velocity-
// dependent drag and a pressure-dependent term (N m), nq = nu = 4.
Eigen::VectorXd KnownForce(const Eigen::VectorXd& x) {
  const Eigen::VectorXd q = x.head(4), dq = x.segment(4, 4), u = x.tail(4);
  Eigen::VectorXd f(4);
  for (int i = 0; i < 4; ++i)
    f[i] = 0.02 * std::sin(3 * q[i]) - 0.004 * dq[i] * std::abs(dq[i]) + 2e-7 * u[i] +
           0.003 * q[(i + 1) % 4] * dq[i] + 0.001;
  return f;
}

ResidualSamples DrawSamples(std::mt19937_64& rng, int n, double noise_nm) {
  ResidualSamples s;
  s.x.resize(n, 12);
  s.r.resize(n, 4);
  std::normal_distribution<double> noise(0.0, noise_nm);
  for (int k = 0; k < n; ++k) {
    Eigen::VectorXd x(12);
    x << Uniform(rng, 4, -0.4, 0.4), Uniform(rng, 4, -1.0, 1.0), Uniform(rng, 4, -3e4, 3e4);
    s.x.row(k) = x.transpose();
    Eigen::VectorXd f = KnownForce(x);
    for (int i = 0; i < 4; ++i) f[i] += noise(rng);
    s.r.row(k) = f.transpose();
  }
  return s;
}

struct Recovery {
  Eigen::VectorXd error_rms;       // r̂ − f (the true force), fresh samples
  Eigen::VectorXd prediction_rms;  // r̂ − (f + noise), fresh samples
  Eigen::VectorXd force_rms;       // f itself
};

Recovery Score(const ResidualModel& m, const ResidualSamples& fresh) {
  Recovery out;
  const int nq = 4;
  out.error_rms = out.prediction_rms = out.force_rms = Eigen::VectorXd::Zero(nq);
  auto ws = m.MakeWorkspace();
  Eigen::VectorXd r(nq);
  for (int k = 0; k < fresh.size(); ++k) {
    const Eigen::VectorXd x = fresh.x.row(k).transpose();
    m.Evaluate(x.head(4), x.segment(4, 4), x.tail(4), ws, r);
    const Eigen::VectorXd f = KnownForce(x);
    out.error_rms += (r - f).cwiseAbs2();
    out.prediction_rms += (r - fresh.r.row(k).transpose()).cwiseAbs2();
    out.force_rms += f.cwiseAbs2();
  }
  for (Eigen::VectorXd* v : {&out.error_rms, &out.prediction_rms, &out.force_rms})
    *v = (*v / fresh.size()).cwiseSqrt();
  return out;
}

class ResidualRecovery : public ::testing::TestWithParam<std::string> {};

TEST_P(ResidualRecovery, RecoversAKnownForceWithinItsStatedErrorOnFreshSamples) {
  std::mt19937_64 rng(5);
  const double noise = 0.002;
  const ResidualSamples fit = DrawSamples(rng, 4000, noise), fresh = DrawSamples(rng, 2000, noise);
  ResidualFitOptions o;
  o.features = GetParam();
  o.use_velocity = true;
  o.degree = 3;
  o.fourier_features = 300;
  o.fourier_bandwidth = 5.0;
  o.ridge = 1e-6;
  const ResidualModel m = FitResidual(4, 4, fit, o);
  const Recovery s = Score(m, fresh);
  for (int i = 0; i < 4; ++i) {
    SCOPED_TRACE(::testing::Message() << "coordinate " << i << ": std_nm " << m.std_nm()[i]
                                      << ", |r̂ − f| " << s.error_rms[i] << ", |r̂ − r| "
                                      << s.prediction_rms[i] << ", |f| " << s.force_rms[i]);
    // The stated error is what a fresh sample shows (within 15 %), never below the noise.
    EXPECT_NEAR(s.prediction_rms[i], m.std_nm()[i], 0.15 * m.std_nm()[i]);
    EXPECT_GE(m.std_nm()[i], 0.95 * noise);
    // The force itself is recovered within the stated error, and the fit explains it: the
    // error is a small part of the force.
    EXPECT_LT(s.error_rms[i], m.std_nm()[i]);
    EXPECT_LT(s.error_rms[i], 0.25 * s.force_rms[i]);
  }
}

INSTANTIATE_TEST_SUITE_P(Features, ResidualRecovery, ::testing::Values("polynomial", "fourier"));

TEST(ResidualFit, RefusesTooFewSamplesAndBadOptions) {
  std::mt19937_64 rng(1);
  ResidualFitOptions o;
  o.features = "polynomial";
  o.use_velocity = true;
  o.degree = 3;  // 455 features of 12 inputs
  EXPECT_THROW(FitResidual(4, 4, DrawSamples(rng, 100, 0.01), o), std::invalid_argument);
  o.degree = 0;
  EXPECT_THROW(FitResidual(4, 4, DrawSamples(rng, 1000, 0.01), o), std::invalid_argument);
  o.degree = 2;
  ResidualSamples bad = DrawSamples(rng, 1000, 0.01);
  bad.r(3, 1) = std::nan("");
  EXPECT_THROW(FitResidual(4, 4, bad, o), std::invalid_argument);
}

// The simulation's residual is a generalised force on the right-hand side, as a GeneralisedForce
// is: a constant residual r₀ and the force d(t) = r₀ give the same trajectory.
TEST(ResidualSimulation, AConstantResidualIsTheSameAsAConstantForce) {
  const ArmModel model = testing::ShippedArm("sopra.yaml");
  const int nq = model.nq(), nu = model.nu();
  ResidualFeatures f;
  f.monomials = {{}};
  Eigen::MatrixXd W(nq, 1);
  W << 0.01, -0.02, 0.005, 0.008;
  const ResidualModel r(nq, nu, f, Eigen::VectorXd::Zero(2 * nq + nu),
                        Eigen::VectorXd::Ones(2 * nq + nu), W, Eigen::VectorXd::Zero(nq));
  const int n = 40;
  const Eigen::VectorXd time = Eigen::VectorXd::LinSpaced(n, 0.0, 0.78);
  Eigen::MatrixXd p(n, model.num_chambers());
  for (int k = 0; k < n; ++k)
    for (int c = 0; c < p.cols(); ++c) p(k, c) = 1e4 * (1 + std::sin(0.3 * k + c));
  ArmData data = model.MakeData();
  Eigen::MatrixXd qa, dqa, qb, dqb, qc, dqc;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(nq);
  ASSERT_TRUE(SimulateArm(model, data, time, p, 0, n, zero, zero, {}, &qa, &dqa, {}, &r));
  const Eigen::VectorXd d = W.col(0);
  ASSERT_TRUE(SimulateArm(model, data, time, p, 0, n, zero, zero, {}, &qb, &dqb,
                          [&](double, Eigen::VectorXd* out) { *out = d; }));
  ASSERT_TRUE(SimulateArm(model, data, time, p, 0, n, zero, zero, {}, &qc, &dqc));
  EXPECT_LT((qa - qb).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_GT((qa - qc).cwiseAbs().maxCoeff(), 1e-3);  // and the force moves the arm
}

// A residual of degree 2 written by hand (the known added force of the pipeline tests below):
// z = x / scale with q in 0.2 rad, dq in 1 rad/s, u in 2e4 Pa. A constant offset, a stiffness
// change, a cross stiffness, extra damping, a pressure gain and a q² term.
ResidualModel KnownQuadraticForce(const ArmModel& model) {
  const int nq = model.nq(), nu = model.nu(), nz = 2 * nq + nu;
  ResidualFeatures f;
  f.monomials = AllMonomials(nz, 2);
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(nq, f.size());
  Eigen::VectorXd scale(nz);
  scale << Eigen::VectorXd::Constant(nq, 0.2), Eigen::VectorXd::Constant(nq, 1.0),
      Eigen::VectorXd::Constant(nu, 2e4);
  auto index = [&](std::vector<int> m) {
    for (int k = 0; k < f.size(); ++k)
      if (f.monomials[k] == m) return k;
    return -1;
  };
  for (int i = 0; i < nq; ++i) {
    W(i, index({})) = 0.002 * (i + 1);
    W(i, index({i})) = -0.01;
    W(i, index({(i + 1) % nq})) = 0.004;
    W(i, index({nq + i})) = -0.003;
    W(i, index({2 * nq + i})) = 0.004;
    W(i, index({i, i})) = 0.005;
  }
  return ResidualModel(nq, nu, f, Eigen::VectorXd::Zero(nz), scale, W,
                       Eigen::VectorXd::Zero(nq));
}

// An open-loop multisine excitation run (100 Hz) of `model` with the added force `truth`.
TimeSeriesLog ExcitedLog(const ArmModel& model, const ResidualModel& truth, std::uint64_t seed,
                         double duration_s) {
  const int nq = model.nq();
  ExcitationOptions eo;
  eo.duration_s = duration_s;
  eo.sample_time_s = 0.01;  // 100 Hz
  eo.seed = static_cast<unsigned>(seed);
  const ExcitationSchedule sched = MakeExcitation(model.num_chambers(), eo);
  const int n = static_cast<int>(sched.time.size());
  TimeSeriesLog log;
  log.source = "simulated seed " + std::to_string(seed);
  log.time = sched.time;
  log.p_meas = sched.pressures;
  log.piece_starts = {0};
  ArmData data = model.MakeData();
  Eigen::MatrixXd q, dq;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(nq);
  EXPECT_TRUE(SimulateArm(model, data, log.time, log.p_meas, 0, n, zero, zero, {}, &q, &dq, {},
                          &truth));
  log.q = q;
  return log;
}

// The pipeline: an arm whose dynamics have a known added force (a residual model of degree 2
// written by hand), excited open loop at 100 Hz; its log's equation-error samples w.r.t. the arm
// without the force, fitted, give back the force on fresh states of another excitation run, and
// the arm with the fitted residual predicts that run almost as well as with the true force.
class ResidualPipeline : public ::testing::TestWithParam<std::string> {};

TEST_P(ResidualPipeline, RecoversAKnownForceFromASimulatedArmsLog) {
  const ArmModel model = testing::ShippedArm("sopra.yaml");
  const int nq = model.nq(), nu = model.nu();
  const ResidualModel truth = KnownQuadraticForce(model);
  // Two runs, different multisines.
  auto run = [&](std::uint64_t seed) { return ExcitedLog(model, truth, seed, 30); };
  const TimeSeriesLog fit_log = run(1), fresh_log = run(2);
  SmoothingOptions so;
  so.half_window_s = 0.03;
  const ResidualSamples fit = EquationErrorSamples(model, {fit_log}, so, 0.2);
  const ResidualSamples fresh = EquationErrorSamples(model, {fresh_log}, so, 0.2);
  ResidualFitOptions o;
  o.features = "polynomial";
  o.use_velocity = true;
  o.degree = 2;
  o.ridge = 1e-8;
  o.smoothing = so;
  o.window_s = 0.1;   // prediction_error: the force held at the window's start state is a
  o.stride_s = 0.05;  // first-order model of a force that moves with the state: short windows
  const ResidualModel m = GetParam() == "prediction_error"
                              ? FitResidualToPrediction(model, {fit_log}, o)
                              : FitResidual(nq, nu, fit, o);
  // On the fresh run's states: the fit against the true force.
  auto ws = m.MakeWorkspace(), wt = truth.MakeWorkspace();
  Eigen::VectorXd r(nq), t(nq), e2 = Eigen::VectorXd::Zero(nq), f2 = Eigen::VectorXd::Zero(nq);
  int used = 0;
  for (int k = 10; k + 10 < fresh.size(); ++k) {  // the smoother's ends are one-sided
    const Eigen::VectorXd x = fresh.x.row(k).transpose();
    m.Evaluate(x.head(nq), x.segment(nq, nq), x.tail(nu), ws, r);
    truth.Evaluate(x.head(nq), x.segment(nq, nq), x.tail(nu), wt, t);
    e2 += (r - t).cwiseAbs2();
    f2 += t.cwiseAbs2();
    ++used;
  }
  for (int i = 0; i < nq; ++i) {
    const double err = std::sqrt(e2[i] / used), force = std::sqrt(f2[i] / used);
    SCOPED_TRACE(::testing::Message() << "coordinate " << i << ": |r̂ − f| " << err << ", |f| "
                                      << force << ", std_nm " << m.std_nm()[i]);
    // equation_error: the smoother's bias in q̄̈ (no noise here) is the same on both runs and
    // partly learned, so std_nm (the scatter about the fit) does not bound it; the force is
    // recovered to 10 %. prediction_error: the force held at each window's start is a first-order
    // model of one that moves with the state (the error halves with the window); to 35 % with
    // 0.1 s windows, about its std_nm.
    EXPECT_LT(err, (GetParam() == "prediction_error" ? 0.35 : 0.1) * force);
  }
  PredictionOptions po;
  po.horizon_s = 1.0;
  po.stride_s = 0.5;
  po.smoothing = so;
  const double physics = MultiStepPredictionError(model, {fresh_log}, po).rmse_rad;
  const double learned = MultiStepPredictionError(model, &m, {fresh_log}, po).rmse_rad;
  const double exact = MultiStepPredictionError(model, &truth, {fresh_log}, po).rmse_rad;
  EXPECT_LT(learned, 0.5 * physics) << "physics " << physics << ", learned " << learned
                                    << ", truth " << exact;
  EXPECT_LT(learned, exact + 0.2 * (physics - exact));
}

INSTANTIATE_TEST_SUITE_P(Targets, ResidualPipeline,
                         ::testing::Values("equation_error", "prediction_error"));

// Leave-one-log-out selection on data whose answer is known: two runs of an arm with an added
// force of degree 2 in (q, dq, u); of degree 1, degree 2 and degree 2 with a crushing ridge,
// cross-validation over the two runs chooses degree 2 with its small ridge, which also
// predicts better than the physics alone; the selection records the logs it read and only those.
TEST(ResidualSelection, LeaveOneLogOutChoosesTheFeaturesOfTheTrueForce) {
  const ArmModel model = testing::ShippedArm("sopra.yaml");
  const ResidualModel truth = KnownQuadraticForce(model);
  const std::vector<TimeSeriesLog> logs = {ExcitedLog(model, truth, 1, 30),
                                           ExcitedLog(model, truth, 2, 30)};
  ResidualFitOptions base;
  base.target = "equation_error";
  base.features = "polynomial";
  base.use_velocity = true;
  base.smoothing.half_window_s = 0.03;
  ResidualSelectionOptions sel;
  sel.method = "cv";
  sel.horizon_s = 0.5;
  for (auto [degree, ridge] : {std::pair{1, 1e-8}, std::pair{2, 1e-8}, std::pair{2, 10.0}}) {
    ResidualCandidate c{"", base};
    c.options.degree = degree;
    c.options.ridge = ridge;
    c.label = DescribeResidualOptions(c.options);
    sel.candidates.push_back(c);
  }
  PredictionOptions po;
  po.smoothing = base.smoothing;
  const ResidualSelection s = SelectResidualOptions(model, logs, sel, po);
  ASSERT_EQ(s.scores.size(), 3u);
  for (const auto& sc : s.scores) SCOPED_TRACE(sc.label + ": " + std::to_string(sc.rmse_rad));
  EXPECT_EQ(s.chosen, 1) << s.scores[0].rmse_rad << " " << s.scores[1].rmse_rad << " "
                         << s.scores[2].rmse_rad << " physics " << s.physics.rmse_rad;
  EXPECT_TRUE(s.scores[1].eligible);
  EXPECT_LT(s.scores[1].rmse_rad, 0.5 * s.physics.rmse_rad);
  EXPECT_LT(s.scores[1].rmse_rad, s.scores[0].rmse_rad);
  EXPECT_LT(s.scores[1].rmse_rad, s.scores[2].rmse_rad);
  EXPECT_EQ(s.logs, (std::vector<std::string>{"simulated seed 1", "simulated seed 2"}));
  // One log leaves nothing to leave out.
  EXPECT_THROW(SelectResidualOptions(model, {logs[0]}, sel, po), std::invalid_argument);
}

// The options file's selection: candidates over the residual_fit keys, refused at their key.
TEST(ResidualSelection, ReadsCandidatesOverTheFitOptionsAndRefusesBadOnes) {
  ResidualFitOptions o;
  ResidualSelectionOptions sel;
  LoadResidualFitOptions(YAML::Load("residual_fit: {ridge: 0.5, window_s: 0.2}\n"
                                    "selection:\n  method: cv\n  candidates:\n"
                                    "    - {features: polynomial, degree: 1}\n    - {seed: 7}\n"),
                         "test.yaml", &o, &sel);
  ASSERT_EQ(sel.candidates.size(), 2u);
  EXPECT_EQ(sel.method, "cv");
  EXPECT_EQ(sel.candidates[0].options.degree, 1);
  EXPECT_EQ(sel.candidates[0].options.ridge, 0.5);     // the base's
  EXPECT_EQ(sel.candidates[1].options.window_s, 0.2);  // the base's
  EXPECT_EQ(sel.candidates[1].options.seed, 7u);
  auto refused = [](const std::string& yaml) {
    ResidualFitOptions x;
    ResidualSelectionOptions y;
    try {
      LoadResidualFitOptions(YAML::Load(yaml), "test.yaml", &x, &y);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(refused("selection: {candidates: [{window_s: 0.1}]}").find("candidates[0].window_s"),
            std::string::npos);
  EXPECT_NE(refused("selection: {method: cv}").find("candidates"), std::string::npos);
  EXPECT_NE(refused("selection: {method: loo}").find("selection.method"), std::string::npos);
}

// The shipped residual (config/residuals/sopra_identified.yaml) records the files it was fitted
// on, selected on and scored on: the selection and the fit read the fit split of
// identification/README.md only, never a held-out log.
TEST(ResidualSelection, TheShippedResidualWasSelectedAndFittedOnTheFitLogsOnly) {
  const ResidualModel m =
      LoadResidualModel(std::string(SOFTMPC_SOURCE_DIR) + "/config/residuals/sopra_identified.yaml");
  const YAML::Node prov = YAML::Load(m.provenance_yaml);
  const std::set<std::string> fit = testing::ProvenanceFileNames(prov["logs"]),
                              held = testing::ProvenanceFileNames(prov["validate"]);
  ASSERT_EQ(prov["selection"]["method"].as<std::string>(), "cv");
  const std::set<std::string> selected = testing::ProvenanceFileNames(prov["selection"]["logs"]);
  EXPECT_EQ(fit, testing::SopraFitLogs());
  EXPECT_EQ(held, testing::SopraHeldOutLogs());
  EXPECT_EQ(selected, fit);
  for (const auto& h : held) {
    EXPECT_EQ(fit.count(h), 0u) << h;
    EXPECT_EQ(selected.count(h), 0u) << h;
  }
  // The chosen candidate is the one whose options the residual was fitted with.
  const int chosen = prov["selection"]["chosen"].as<int>();
  ASSERT_GE(chosen, 0);
  const std::string label = prov["selection"]["candidates"][chosen]["label"].as<std::string>();
  EXPECT_NE(label.find(prov["target"].as<std::string>()), std::string::npos) << label;
  EXPECT_NE(label.find(prov["features"].as<std::string>()), std::string::npos) << label;
}

}  // namespace
}  // namespace softmpc
