// TwinPlant: every part off is the cvode plant on the same arm exactly; each part does what its
// equations say (the disturbance is the coloured force and moves the static equilibrium as the
// model's statics predict; the valves follow the closed-form step response of lead, dead time
// and lag, and saturate; the measurement is the delayed truth plus noise of the stated variance
// with dropouts at the stated rate); seeds reproduce and differ; a restored twin continues
// exactly; bad options are refused at their key.
#include "plants/twin_plant.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <random>
#include <vector>

#include "common/config_error.h"
#include "model/actuation.h"
#include "model/kinematics.h"
#include "model/statics.h"
#include "plants/estimator.h"
#include "plants/mismatch.h"
#include "plants/plant_factory.h"
#include "tests/common/arm_fixtures.h"

namespace softmpc {
namespace {

using testing::ShippedArm;
using testing::ShippedArmFile;

// The twin's options with every part off, on the identified arm.
TwinPlantOptions PartsOff() {
  TwinPlantOptions o;
  o.cvode.rtol = 1e-8;
  o.cvode.atol = 1e-10;
  o.cvode.mismatch.arm_file = ShippedArmFile("sopra_identified.yaml");
  o.disturbance.std_nm = Eigen::Vector4d(0.004, 0.003, 0.002, 0.001);
  o.disturbance.correlation_time_s = Eigen::Vector4d(0.2, 0.2, 0.1, 0.1);
  o.valve_response.tau_s = Eigen::VectorXd::Constant(6, 0.045);
  o.valve_response.dead_time_s = Eigen::VectorXd::Constant(6, 0.03);
  o.valve_response.overshoot = Eigen::VectorXd::Constant(6, 0.3);
  o.valve_response.overshoot_time_s = Eigen::VectorXd::Constant(6, 0.08);
  o.valve_response.gain = Eigen::VectorXd::Constant(6, 0.97);
  o.valve_response.saturation_pa = Eigen::VectorXd::Constant(6, 60000);
  o.measurement.q_noise_rad = Eigen::Vector4d(0.002, 0.002, 0.004, 0.004);
  o.measurement.latency_s = 0.03;
  o.measurement.dropout_rate_hz = 2;
  o.measurement.dropout_mean_s = 0.1;
  return o;
}

TwinPlantOptions AllOn() {
  TwinPlantOptions o = PartsOff();
  o.damping.enabled = o.disturbance.enabled = o.valve_response.enabled = o.measurement.enabled = true;
  o.damping.scale = 0.5;
  o.measurement.tip_from_markers = true;  // its held q is part of the restored state too
  o.measurement.velocity_interval_s = 0.02;  // and the previous frame's
  // The tip offset too (its noise is part of the state a restored twin continues from).
  auto& t = o.measurement.tip_offset;
  t.enabled = true;
  t.x_m = t.y_m = t.z_m = Eigen::VectorXd::Constant(15, 0.002);
  t.std_m = Eigen::Vector3d(0.003, 0.003, 0.002);
  t.correlation_time_s = Eigen::Vector3d(0.15, 0.15, 0.15);
  return o;
}

// A command that moves the arm: each chamber a slow sine of its own phase (Pa).
Eigen::VectorXd Command(double t) {
  Eigen::VectorXd c(6);
  for (int j = 0; j < 6; ++j) c[j] = 20000 + 15000 * std::sin(2.0 * t + 1.1 * j);
  return c;
}

TEST(TwinPlant, EveryPartOffIsTheCvodePlantOnTheSameArmExactly) {
  const ArmModel nominal = ShippedArm("sopra_mirrored.yaml");
  TwinPlant twin(nominal, PartsOff());
  CvodePlantOptions c = PartsOff().cvode;
  CvodePlant cvode(nominal, c);
  const Eigen::Vector4d q0(0.1, -0.05, 0.2, 0.1);
  twin.Reset(twin.RestState(q0, Command(0)));
  cvode.Reset(cvode.RestState(q0, Command(0)));
  for (int k = 0; k < 200; ++k) {
    ASSERT_EQ(twin.Step(0.01, Command(0.01 * k)), StepStatus::kOk);
    ASSERT_EQ(cvode.Step(0.01, Command(0.01 * k)), StepStatus::kOk);
    const Measurement& a = twin.Measure();
    const Measurement& b = cvode.Measure();
    ASSERT_EQ(a.q_true, b.q_true) << "step " << k;
    ASSERT_EQ(a.frames.back().matrix(), b.frames.back().matrix()) << "step " << k;
    ASSERT_EQ(a.chamber_pressures, b.chamber_pressures) << "step " << k;
  }
}

// The damping part is the identified arm with every segment's damping scaled: step for step the
// cvode plant on that arm, and the arm's swing after a release lasts longer.
TEST(TwinPlant, TheDampingPartIsTheArmWithItsDampingScaled) {
  const ArmModel nominal = ShippedArm("sopra_mirrored.yaml");
  TwinPlantOptions o = PartsOff();
  o.damping.enabled = true;
  o.damping.scale = 0.3;
  TwinPlant twin(nominal, o);
  ArmParams scaled = ShippedArm("sopra_identified.yaml").params();
  for (SegmentParams& s : scaled.segments) s.damping_nms_per_rad *= 0.3;
  CvodePlantOptions c = PartsOff().cvode;
  c.mismatch = MismatchOptions{};
  CvodePlant cvode(ArmModel::FromParams(scaled), c);
  CvodePlant identified(nominal, PartsOff().cvode);
  const Eigen::Vector4d q0(0.3, -0.1, 0.4, 0.2);  // released from rest with no pressure
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(6);
  twin.Reset(twin.RestState(q0, zero));
  cvode.Reset(cvode.RestState(q0, zero));
  identified.Reset(identified.RestState(q0, zero));
  double speed_twin = 0, speed_identified = 0;  // mean |q̇| over the swing
  for (int k = 0; k < 150; ++k) {
    ASSERT_EQ(twin.Step(0.01, zero), StepStatus::kOk);
    ASSERT_EQ(cvode.Step(0.01, zero), StepStatus::kOk);
    ASSERT_EQ(identified.Step(0.01, zero), StepStatus::kOk);
    ASSERT_EQ(twin.Measure().q_true, cvode.Measure().q_true) << "step " << k;
    speed_twin += twin.Measure().dq_true.norm();
    speed_identified += identified.Measure().dq_true.norm();
  }
  EXPECT_GT(speed_twin, 1.3 * speed_identified);
  o.damping.scale = 0;
  EXPECT_THROW(TwinPlant(nominal, o), std::invalid_argument);
}

// The arm from run to run: each segment's stiffness times e^(σ_s z_s), drawn once from the seed.
// Over 400 seeds ln(k / k_identified) has mean 0 and std σ_s (within their 99 % bands), the two
// segments' draws are uncorrelated, a seed gives its arm again, and the rest of the arm is the
// identified one. Off, or σ = 0: the identified stiffness.
TEST(TwinPlant, TheArmVariationDrawsEachSegmentsStiffnessFromItsSeed) {
  const ArmModel nominal = ShippedArm("sopra_mirrored.yaml");
  const ArmParams identified = ShippedArm("sopra_identified.yaml").params();
  TwinPlantOptions o = PartsOff();
  o.arm_variation.enabled = true;
  o.arm_variation.stiffness_log_std = Eigen::Vector2d(0.07, 0.12);
  const int n = 400;
  Eigen::MatrixXd lk(n, 2);
  for (int i = 0; i < n; ++i) {
    o.cvode.sensor.seed = 1000 + i;
    const TwinPlant twin(nominal, o);
    const ArmParams& p = twin.model().params();
    for (int s = 0; s < 2; ++s) {
      lk(i, s) = std::log(p.segments[s].stiffness_nm_per_rad /
                          identified.segments[s].stiffness_nm_per_rad);
      ASSERT_EQ(p.segments[s].damping_nms_per_rad, identified.segments[s].damping_nms_per_rad);
      ASSERT_EQ(p.segments[s].actuation_gain_nm_per_pa,
                identified.segments[s].actuation_gain_nm_per_pa);
    }
  }
  for (int s = 0; s < 2; ++s) {
    const double sigma = o.arm_variation.stiffness_log_std[s];
    const double mean = lk.col(s).mean();
    const double sd = std::sqrt((lk.col(s).array() - mean).square().sum() / (n - 1));
    EXPECT_LT(std::abs(mean), 2.58 * sigma / std::sqrt(n)) << s;
    EXPECT_NEAR(sd, sigma, 2.58 * sigma / std::sqrt(2.0 * (n - 1))) << s;
  }
  const Eigen::ArrayXd a = lk.col(0).array() - lk.col(0).mean(),
                      b = lk.col(1).array() - lk.col(1).mean();
  EXPECT_LT(std::abs((a * b).sum() / std::sqrt(a.square().sum() * b.square().sum())),
            2.58 / std::sqrt(n));
  o.cvode.sensor.seed = 1003;
  EXPECT_EQ(TwinPlant(nominal, o).model().params().segments[1].stiffness_nm_per_rad,
            std::exp(lk(3, 1)) * identified.segments[1].stiffness_nm_per_rad);
  o.arm_variation.enabled = false;
  EXPECT_EQ(TwinPlant(nominal, o).model().params().segments[0].stiffness_nm_per_rad,
            identified.segments[0].stiffness_nm_per_rad);
  o.arm_variation.enabled = true;
  o.arm_variation.stiffness_log_std = Eigen::Vector3d(0.1, 0.1, 0.1);
  try {
    TwinPlant bad(nominal, o);
    ADD_FAILURE() << "three entries for two segments accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("arm_variation.stiffness_log_std must have 2 entries"),
              std::string::npos) << e.what();
  }
}

TEST(TwinPlant, TheDisturbanceIsTheColouredForceOfItsSeed) {
  TwinPlantOptions o = PartsOff();
  o.disturbance.enabled = true;
  o.cvode.sensor.seed = 11;
  const ArmModel nominal = ShippedArm("sopra_mirrored.yaml");
  TwinPlant twin(nominal, o);
  // Independently: the cvode plant driven with the force of a ColouredNoise of the same law,
  // seeded as the twin documents (the disturbance stream of the sensor seed), set on its grid.
  CvodePlant cvode(nominal, o.cvode);
  ColouredNoiseOptions n;
  n.std = o.disturbance.std_nm;
  n.correlation_time_s = o.disturbance.correlation_time_s;
  n.step_s = o.disturbance.step_s;
  n.seed = SplitMixSeed(11, 0x7477696e64697374ULL);
  ColouredNoise noise(n);
  const Eigen::Vector4d q0 = Eigen::Vector4d::Zero();
  twin.Reset(twin.RestState(q0, Command(0)));
  cvode.Reset(cvode.RestState(q0, Command(0)));
  double moved = 0;
  for (int k = 0; k < 150; ++k) {
    ASSERT_EQ(twin.Step(0.01, Command(0)), StepStatus::kOk);
    noise.AdvanceTo(0.01 * k);
    cvode.SetGeneralisedForce(noise.value());
    ASSERT_EQ(cvode.Step(0.01, Command(0)), StepStatus::kOk);
    EXPECT_EQ(twin.inner().q(), cvode.q()) << "step " << k;
    moved =
        std::max(moved, (twin.inner().q() - twin.RestState(q0, Command(0)).values.head(4)).norm());
  }
  EXPECT_GT(moved, 0.0);
}

TEST(TwinPlant, ASteadyForceMovesTheEquilibriumAsTheStaticsSay) {
  // A force held on a 10 s grid is constant over an 8 s run: the arm settles where
  // K q + g(q) = A u + d (model/statics.h), d the force the twin reports.
  TwinPlantOptions o = PartsOff();
  o.disturbance.enabled = true;
  o.disturbance.std_nm = Eigen::Vector4d(0.02, 0.02, 0.005, 0.005);
  o.disturbance.correlation_time_s = Eigen::Vector4d::Constant(1);
  o.disturbance.step_s = 10;
  TwinPlant twin(ShippedArm("sopra_mirrored.yaml"), o);
  const Eigen::VectorXd p = Command(0.3);
  twin.Reset(twin.RestState(Eigen::Vector4d::Zero(), p));
  const Eigen::VectorXd d = twin.disturbance();
  for (int k = 0; k < 800; ++k) ASSERT_EQ(twin.Step(0.01, p), StepStatus::kOk);
  ASSERT_EQ(twin.disturbance(), d);
  ASSERT_GT(d.norm(), 1e-3);
  const ArmModel& m = twin.model();
  ArmData data = m.MakeData();
  Eigen::VectorXd u(m.nu());
  ChamberToPseudo(m, p, u);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(m.nq()), q_free = q;
  ASSERT_TRUE(SolveStaticEquilibrium(m, data, u, q, {}, d).converged);
  ASSERT_TRUE(SolveStaticEquilibrium(m, data, u, q_free).converged);
  // The force moved it (far more than the tolerance), and to where the statics say (the slowest
  // mode, segment 2's d/k ≈ 0.6 s, has decayed by e^(−13) after 8 s).
  EXPECT_GT((q - q_free).norm(), 0.02);
  EXPECT_LT((twin.inner().q() - q).norm(), 1e-3 * (q - q_free).norm());
}

TEST(TwinPlant, ValvesFollowTheStepResponseOfLeadDeadTimeAndLag) {
  TwinPlantOptions o = PartsOff();
  o.valve_response.enabled = true;
  o.disturbance.step_s = 0.0005;  // the lead's grid: its zero-order hold is then negligible
  TwinPlant twin(ShippedArm("sopra_mirrored.yaml"), o);
  twin.Reset(twin.RestState(Eigen::Vector4d::Zero(), Eigen::VectorXd::Zero(6)));
  Eigen::VectorXd c = Eigen::VectorXd::Zero(6);
  c[0] = 30000;  // below saturation
  c[3] = 64000;  // above it: settles at the saturation, not at gain · c
  const double tau = 0.045, td = 0.03, k = 0.3, to = 0.08, g = 0.97;
  double worst = 0, peak = 0, expected_peak = 0;
  for (int i = 1; i <= 600; ++i) {
    ASSERT_EQ(twin.Step(0.001, c), StepStatus::kOk);
    const double t = 0.001 * i, s = t - td;
    // Closed form of g c (1 + k e^(−s/τo)) through the lag τ from rest, s = t − T_d.
    const double expected =
        s <= 0 ? 0.0
               : g * c[0] *
                     (1 - std::exp(-s / tau) +
                      k * to / (to - tau) * (std::exp(-s / to) - std::exp(-s / tau)));
    worst = std::max(worst, std::abs(twin.inner().pressures()[0] - expected));
    peak = std::max(peak, twin.inner().pressures()[0]);
    expected_peak = std::max(expected_peak, expected);
  }
  EXPECT_LT(worst, 0.005 * c[0]);
  EXPECT_GT(expected_peak, 1.03 * g * c[0]);       // these numbers overshoot …
  EXPECT_NEAR(peak, expected_peak, 0.002 * c[0]);  // … and the plant does too
  EXPECT_NEAR(twin.inner().pressures()[0], g * c[0], 1e-3 * c[0]);
  EXPECT_NEAR(twin.inner().pressures()[3], 60000, 1.0);
}

TEST(TwinPlant, TheMeasurementIsTheDelayedTruthWithItsNoise) {
  TwinPlantOptions o = PartsOff();
  o.cvode.rtol = 1e-6;
  o.measurement.enabled = true;
  o.measurement.dropout_rate_hz = 0;
  TwinPlant twin(ShippedArm("sopra_mirrored.yaml"), o);
  twin.Reset(twin.RestState(Eigen::Vector4d::Zero(), Command(0)));
  std::vector<Eigen::VectorXd> truth;  // q at every 0.01 s
  Eigen::Vector4d sum = Eigen::Vector4d::Zero(), sq = Eigen::Vector4d::Zero();
  int n = 0;
  for (int k = 0; k < 1500; ++k) {
    ASSERT_EQ(twin.Step(0.01, Command(0.01 * k)), StepStatus::kOk);
    truth.push_back(twin.inner().q());
    const Measurement& m = twin.Measure();
    // The frames are the measured q's kinematics.
    ArmData data = twin.model().MakeData();
    Kinematics(twin.model(), data, twin.measured_q());
    ASSERT_TRUE(m.frames.back().isApprox(data.frames.back(), 1e-12));
    if (k < 3) continue;
    // 0.03 s ago is exactly three steps back.
    const Eigen::VectorXd e = twin.measured_q() - truth[k - 3];
    sum += e;
    sq += e.cwiseProduct(e);
    ++n;
  }
  for (int i = 0; i < 4; ++i) {
    const double var = sq[i] / n - (sum[i] / n) * (sum[i] / n);
    const double sigma = o.measurement.q_noise_rad[i];
    // Sample variance of n independent normals: relative standard error √(2/n); 4 of them.
    EXPECT_NEAR(var / (sigma * sigma), 1.0, 4 * std::sqrt(2.0 / n)) << "coordinate " << i;
    EXPECT_NEAR(sum[i] / n, 0.0, 4 * sigma / std::sqrt(n)) << "coordinate " << i;
  }
}

// With velocity_interval_s each measurement carries the frame Δ before it with its own noise draw:
// the estimator's velocity: frames gives the true q's difference over Δ plus (n_t − n_{t−Δ})/Δ,
// of variance 2σ²/Δ² and correlated with the measured q's noise n_t by 1/√2; without noise it is
// the true difference exactly. Without the option the measured q is drawn as with it.
TEST(TwinPlant, TheLabsVelocityIsTheDifferenceOfTwoNoisyFramesAnIntervalApart) {
  auto run = [](double sigma, double interval, std::vector<Eigen::VectorXd>* truth,
                std::vector<Eigen::VectorXd>* measured, std::vector<Eigen::VectorXd>* rates) {
    TwinPlantOptions o = PartsOff();
    o.cvode.rtol = 1e-6;
    o.measurement.enabled = true;
    o.measurement.dropout_rate_hz = 0;
    o.measurement.q_noise_rad = Eigen::Vector4d::Constant(sigma);
    o.measurement.velocity_interval_s = interval;
    TwinPlant twin(ShippedArm("sopra_mirrored.yaml"), o);
    twin.Reset(twin.RestState(Eigen::Vector4d::Zero(), Command(0)));
    EstimatorOptions e;
    e.velocity = EstimatorOptions::Velocity::kFrames;
    StateEstimator est(twin.model(), e);
    for (int k = 0; k < 1200; ++k) {
      EXPECT_EQ(twin.Step(0.01, Command(0.01 * k)), StepStatus::kOk);
      truth->push_back(twin.inner().q());
      const Measurement& m = twin.Measure();
      measured->push_back(twin.measured_q());
      if (interval == 0) {
        EXPECT_TRUE(m.previous_frames.empty());
        continue;
      }
      EXPECT_EQ(m.previous_interval_s, interval);
      est.Update(m);
      rates->push_back(est.dq());
    }
  };
  // Latency 0.03 s and Δ 0.01 s on the 0.01 s grid: the frames are the truth 3 and 4 steps back.
  std::vector<Eigen::VectorXd> truth, measured, rates;
  run(0.0, 0.01, &truth, &measured, &rates);
  double motion = 0;
  for (int k = 4; k < 1200; ++k) {
    const Eigen::VectorXd exact = (truth[k - 3] - truth[k - 4]) / 0.01;
    ASSERT_LT((rates[k] - exact).cwiseAbs().maxCoeff(), 1e-8) << k;
    motion += exact.norm() / 1196;
  }
  ASSERT_GT(motion, 0.05);  // the arm moves (rad/s)

  const double sigma = 0.003, dt = 0.01;
  std::vector<Eigen::VectorXd> truth2, measured2, rates2;
  run(sigma, dt, &truth2, &measured2, &rates2);
  Eigen::Vector4d var = Eigen::Vector4d::Zero(), cov = Eigen::Vector4d::Zero();
  int n = 0;
  for (int k = 4; k < 1200; ++k, ++n) {
    const Eigen::VectorXd rate_noise = rates2[k] - (truth2[k - 3] - truth2[k - 4]) / dt;
    const Eigen::VectorXd q_noise = measured2[k] - truth2[k - 3];
    var += rate_noise.cwiseProduct(rate_noise);
    cov += rate_noise.cwiseProduct(q_noise);
  }
  for (int i = 0; i < 4; ++i) {
    const double expected = 2 * sigma * sigma / (dt * dt);
    EXPECT_NEAR(var[i] / n / expected, 1.0, 4 * std::sqrt(2.0 / n)) << i;
    // corr(n_t − n_{t−Δ}, n_t) = 1/√2; its sample standard error about 0.5/√n.
    const double corr = cov[i] / n / std::sqrt(var[i] / n * sigma * sigma);
    EXPECT_NEAR(corr, 1 / std::sqrt(2.0), 4 * 0.5 / std::sqrt(n)) << i;
  }
  std::vector<Eigen::VectorXd> truth3, measured3, none;
  run(sigma, 0.0, &truth3, &measured3, &none);
  EXPECT_EQ(measured3, measured2);  // the same draws for the frame itself
  // With the rest of the measurement off: the true q's frame Δ before, no latency, no noise.
  TwinPlantOptions o = PartsOff();
  o.cvode.rtol = 1e-6;
  o.measurement.velocity_interval_s = 0.01;
  TwinPlant twin(ShippedArm("sopra_mirrored.yaml"), o);
  twin.Reset(twin.RestState(Eigen::Vector4d::Zero(), Command(0)));
  EstimatorOptions e;
  e.velocity = EstimatorOptions::Velocity::kFrames;
  StateEstimator est(twin.model(), e);
  Eigen::VectorXd before = twin.inner().q();
  for (int k = 0; k < 200; ++k) {
    ASSERT_EQ(twin.Step(0.01, Command(0.01 * k)), StepStatus::kOk);
    const Measurement& m = twin.Measure();
    ASSERT_TRUE(est.Update(m));
    ASSERT_LT((est.dq() - (twin.inner().q() - before) / 0.01).cwiseAbs().maxCoeff(), 1e-8) << k;
    ASSERT_LT((est.q() - twin.inner().q()).cwiseAbs().maxCoeff(), 1e-10) << k;
    before = twin.inner().q();
  }
}

// With tip_from_markers the tip frame's position is the kinematics of the delayed true q (motion
// capture's markers), its rotation and the other frames the noisy measured q's; the measured q
// is as noisy as without it.
TEST(TwinPlant, TheTipFromTheMarkersIsTheDelayedTrueTipWithTheMeasuredRotation) {
  TwinPlantOptions o = PartsOff();
  o.cvode.rtol = 1e-6;
  o.measurement.enabled = true;
  o.measurement.dropout_rate_hz = 0;
  o.measurement.tip_from_markers = true;
  TwinPlant twin(ShippedArm("sopra_mirrored.yaml"), o);
  twin.Reset(twin.RestState(Eigen::Vector4d::Zero(), Command(0)));
  std::vector<Eigen::VectorXd> truth;
  ArmData measured = twin.model().MakeData(), markers = twin.model().MakeData();
  double noise = 0;
  for (int k = 0; k < 300; ++k) {
    ASSERT_EQ(twin.Step(0.01, Command(0.01 * k)), StepStatus::kOk);
    truth.push_back(twin.inner().q());
    const Measurement& m = twin.Measure();
    if (k < 3) continue;
    Kinematics(twin.model(), measured, twin.measured_q());
    Kinematics(twin.model(), markers, truth[k - 3]);  // 0.03 s ago
    ASSERT_TRUE(m.frames.back().translation().isApprox(markers.frames.back().translation(), 1e-12))
        << "step " << k;
    ASSERT_TRUE(m.frames.back().linear().isApprox(measured.frames.back().linear(), 1e-12));
    ASSERT_TRUE(m.frames[1].isApprox(measured.frames[measured.frame_of_segment_end[0]], 1e-12));
    noise += (twin.measured_q() - truth[k - 3]).norm();
  }
  EXPECT_GT(noise / 297, 0.002);  // the measured q keeps its noise (σ 0.002-0.004 rad each)
}

TEST(TwinPlant, DropoutsHoldTheFramesAtTheirRate) {
  TwinPlantOptions o = PartsOff();
  o.cvode.rtol = 1e-6;
  o.measurement.enabled = true;
  o.measurement.q_noise_rad = Eigen::Vector4d::Constant(1e-3);  // every fresh sample differs
  o.measurement.dropout_rate_hz = 5;
  o.measurement.dropout_mean_s = 0.05;
  TwinPlant twin(ShippedArm("sopra_mirrored.yaml"), o);
  // At rest under a constant command: the integrator has nothing to do, the samples are cheap.
  const Eigen::VectorXd p = Eigen::VectorXd::Constant(6, 10000);
  twin.Reset(twin.RestState(Eigen::Vector4d::Zero(), p));
  const double dt = 0.01;
  int held = 0, events = 0, samples = 0;
  bool in_dropout = false;
  Eigen::Vector3d last = Eigen::Vector3d::Constant(NAN);
  for (int k = 0; k < 20000; ++k) {  // 200 s
    ASSERT_EQ(twin.Step(dt, p), StepStatus::kOk);
    const Eigen::Vector3d tip = twin.Measure().frames.back().translation();
    const bool same = tip == last;
    held += same;
    events += same && !in_dropout;
    in_dropout = same;
    last = tip;
    ++samples;
  }
  // Dropouts start at rate λ between fresh samples and hold for exponential times of mean μ,
  // seen on the grid of dt: a dropout holds ⌈D/dt⌉ samples (D its duration), one at least, so
  // its mean held count is 1/(1 − e^(−dt/μ)); a fresh sample starts one with probability
  // 1 − e^(−λ dt). Per fresh sample: e = 1 − e^(−λ dt) dropouts and e·m held samples.
  const double lambda = 5, mu = 0.05;
  const double e = 1 - std::exp(-lambda * dt), m = 1 / (1 - std::exp(-dt / mu));
  const double fresh = samples / (1 + e * m);
  const double expected_events = e * fresh;
  EXPECT_NEAR(events, expected_events, 4 * std::sqrt(expected_events));
  EXPECT_NEAR(held, e * m * fresh, 4 * std::sqrt(expected_events) * m);
}

TEST(TwinPlant, ASeedReproducesAndAnotherDiffers) {
  auto run = [](std::uint64_t seed) {
    TwinPlantOptions o = AllOn();
    o.cvode.sensor.seed = seed;
    TwinPlant twin(ShippedArm("sopra_mirrored.yaml"), o);
    twin.Reset(twin.RestState(Eigen::Vector4d::Zero(), Command(0)));
    std::vector<Eigen::Vector3d> tips;
    for (int k = 0; k < 100; ++k) {
      twin.Step(0.01, Command(0.01 * k));
      tips.push_back(twin.Measure().frames.back().translation());
    }
    return tips;
  };
  EXPECT_EQ(run(3), run(3));
  EXPECT_NE(run(3), run(4));
}

TEST(TwinPlant, ARestoredTwinContinuesExactly) {
  const ArmModel nominal = ShippedArm("sopra_mirrored.yaml");
  TwinPlant a(nominal, AllOn());
  a.Reset(a.RestState(Eigen::Vector4d::Zero(), Command(0)));
  for (int k = 0; k < 77; ++k) {
    a.Step(0.01, Command(0.01 * k));
    a.Measure();
  }
  const PlantState saved = a.state();
  TwinPlant b(nominal, AllOn());
  b.Reset(saved);
  for (int k = 77; k < 200; ++k) {
    a.Step(0.01, Command(0.01 * k));
    b.Step(0.01, Command(0.01 * k));
    const Measurement &ma = a.Measure(), &mb = b.Measure();
    ASSERT_EQ(ma.frames.back().matrix(), mb.frames.back().matrix()) << k;
    ASSERT_EQ(ma.previous_frames.size(), 3u);
    ASSERT_EQ(ma.previous_frames[1].matrix(), mb.previous_frames[1].matrix()) << k;
    ASSERT_EQ(a.inner().q(), b.inner().q()) << k;
  }
  EXPECT_THROW(b.Reset(PlantState{"cvode", 0, saved.values}), std::invalid_argument);
  PlantState cut = saved;
  cut.values.conservativeResize(cut.values.size() - 1);
  EXPECT_THROW(b.Reset(cut), std::invalid_argument);
}

TEST(TwinPlant, ABadCommandIsRejectedAndThePreviousHeld) {
  TwinPlant twin(ShippedArm("sopra_mirrored.yaml"), AllOn());
  twin.Reset(twin.RestState(Eigen::Vector4d::Zero(), Command(0)));
  Eigen::VectorXd bad = Command(0);
  bad[2] = NAN;
  EXPECT_EQ(twin.Step(0.01, bad), StepStatus::kCommandRejected);
  EXPECT_TRUE(twin.inner().pressures().allFinite());
}

TEST(TwinPlant, ListsOfTheWrongLengthAreRefusedAtTheirKey) {
  YAML::Node o = YAML::Load(
      "disturbance: {enabled: true, std_nm: [0.1, 0.1], correlation_time_s: [0.1, 0.1]}");
  try {
    MakePlant("twin", ShippedArm("sopra.yaml"), o, {}, std::nullopt, "scenario.yaml", "twin.yaml");
    FAIL() << "accepted two entries for four coordinates";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("disturbance.std_nm"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("4 entries"), std::string::npos) << e.what();
  }
  YAML::Node v = YAML::Load(
      "valve_response: {enabled: true, tau_s: [0.1], dead_time_s: [0.1],"
      " overshoot: [0.1, 0.2], overshoot_time_s: [0.1], gain: [1],"
      " saturation_pa: [1000]}");
  EXPECT_THROW(MakePlant("twin", ShippedArm("sopra.yaml"), v, {}, std::nullopt, "s", "t"),
               ConfigError);
}


// A moving start (the free-run check's windows): q, q̇ and the pressures as given, the valves
// feeling the held command until the dead time has passed, then the new one; for the cvode plant
// and the twin (valves on) alike, against the closed-form lag.
TEST(TwinPlant, AMovingStartHasItsVelocityPressuresAndHeldCommand) {
  TwinPlantOptions o = PartsOff();
  o.valve_response.enabled = true;
  o.valve_response.overshoot.setZero();
  o.valve_response.gain.setOnes();
  o.disturbance.step_s = 0.001;
  const ArmModel nominal = ShippedArm("sopra_mirrored.yaml");
  TwinPlant twin(nominal, o);
  CvodePlant cvode(nominal, PartsOff().cvode);
  const Eigen::Vector4d q(0.1, -0.1, 0.2, 0.0), dq(0.5, -0.3, 0.2, 1.0);
  const Eigen::VectorXd p0 = Eigen::VectorXd::Constant(6, 20000);
  const Eigen::VectorXd held = Eigen::VectorXd::Constant(6, 30000);
  const Eigen::VectorXd next = Eigen::VectorXd::Constant(6, 5000);
  for (Plant* plant : std::vector<Plant*>{&twin, &cvode}) {
    plant->Reset(plant->MovingState(q, dq, p0, held));
    const Measurement& m0 = plant->Measure();
    EXPECT_EQ(m0.q_true, Eigen::VectorXd(q));
    EXPECT_EQ(m0.dq_true, Eigen::VectorXd(dq));
    EXPECT_EQ(m0.chamber_pressures, p0);
    const double tau = plant == &twin ? 0.045 : 0, td = plant == &twin ? 0.03 : 0;
    if (plant != &twin) continue;  // the cvode plant's valves are the arm file's, per chamber
    for (int i = 1; i <= 60; ++i) {
      plant->Step(0.001, next);
      const double t = 0.001 * i;
      // Towards `held` until the dead time, then towards `next`.
      const double at_td = held[0] + (p0[0] - held[0]) * std::exp(-td / tau);
      const double expected = t <= td ? held[0] + (p0[0] - held[0]) * std::exp(-t / tau)
                                      : next[0] + (at_td - next[0]) * std::exp(-(t - td) / tau);
      EXPECT_NEAR(plant->Measure().chamber_pressures[0], expected, 1.0) << "t = " << t;
    }
  }
}


// The lab's tip: without the last connector the tip frame is the end of the last segment, the
// connector's length short of the cvode plant's tip along the tip frame's −z, the other frames
// unchanged; with the rest of the measurement off it applies to the true q.
TEST(TwinPlant, TheLabsTipLeavesTheLastConnectorOut) {
  TwinPlantOptions o = PartsOff();
  o.measurement.tip_connector = false;
  const ArmModel nominal = ShippedArm("sopra_mirrored.yaml");
  TwinPlant twin(nominal, o);
  CvodePlant cvode(nominal, PartsOff().cvode);
  const Eigen::Vector4d q(0.3, -0.2, 0.4, 0.5);
  twin.Reset(twin.RestState(q, Command(0)));
  cvode.Reset(cvode.RestState(q, Command(0)));
  for (int k = 0; k < 20; ++k) {
    twin.Step(0.01, Command(0.01 * k));
    cvode.Step(0.01, Command(0.01 * k));
  }
  const Measurement& a = twin.Measure();
  const Measurement& b = cvode.Measure();
  ASSERT_EQ(a.q_true, b.q_true);
  const double connector = twin.model().params().segments.back().connector_length_m;
  ASSERT_GT(connector, 0.01);
  const Eigen::Isometry3d& tip = b.frames.back();
  const Eigen::Vector3d lab_tip = tip.translation() - tip.linear() * Eigen::Vector3d(0, 0, -connector);
  EXPECT_LT((a.frames.back().translation() - lab_tip).norm(), 1e-12);
  EXPECT_TRUE(a.frames[1].isApprox(b.frames[1], 1e-12));
}


// A residual r = c + W_q q (polynomial features 1, q0..q3, inputs unscaled), written to a file as
// `softmpc identify --fit residual` writes one.
std::string LinearResidualFile(const std::string& name, const Eigen::VectorXd& c,
                               const Eigen::MatrixXd& w_q) {
  const int nq = static_cast<int>(c.size()), nu = nq;
  ResidualFeatures f;
  f.type = "polynomial";
  f.monomials.push_back({});
  for (int i = 0; i < nq; ++i) f.monomials.push_back({i});
  Eigen::MatrixXd w(nq, 1 + nq);
  w << c, w_q;
  const ResidualModel r(nq, nu, f, Eigen::VectorXd::Zero(2 * nq + nu),
                        Eigen::VectorXd::Ones(2 * nq + nu), w, Eigen::VectorXd::Zero(nq));
  const std::string file = ::testing::TempDir() + "/" + name + ".yaml";  // one per test: ctest runs them at once
  SaveResidualModel(r, file);
  return file;
}

// The residual part, against two independent computations: a residual c − ΔK q moves the arm's
// static equilibrium to that of the arm with stiffness K + ΔK under the force c (model/statics.h
// on the stiffer arm); and a moving arm driven by it is the cvode plant given r at its own state
// on the residual's grid, step for step.
TEST(TwinPlant, TheResidualActsAsTheForceOfItsModelAtThePlantsState) {
  const ArmModel nominal = ShippedArm("sopra_mirrored.yaml");
  TwinPlantOptions o = PartsOff();
  o.residual.enabled = true;
  const Eigen::Vector4d c(0.01, -0.008, 0.004, 0.002);
  const double extra = 0.3;  // ΔK = 0.3 K
  {
    TwinPlant probe(nominal, PartsOff());
    o.residual.file = LinearResidualFile("twin_stiffening_residual", c, -extra * probe.model().K());
  }
  TwinPlant twin(nominal, o);
  const Eigen::VectorXd p = Command(0.3);
  twin.Reset(twin.RestState(Eigen::Vector4d::Zero(), p));
  for (int k = 0; k < 1000; ++k) ASSERT_EQ(twin.Step(0.01, p), StepStatus::kOk);
  MismatchOptions stiffer = o.cvode.mismatch;
  stiffer.stiffness_scale = 1 + extra;
  const ArmModel m = ArmModel::FromParams(PlantArmParams(nominal.params(), stiffer));
  ArmData data = m.MakeData();
  Eigen::VectorXd u(m.nu());
  ChamberToPseudo(m, p, u);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(m.nq()), q_plain = q;
  ASSERT_TRUE(SolveStaticEquilibrium(m, data, u, q, {}, c).converged);
  ASSERT_TRUE(SolveStaticEquilibrium(twin.model(), data, u, q_plain).converged);
  EXPECT_GT((q - q_plain).norm(), 0.02);
  EXPECT_LT((twin.inner().q() - q).norm(), 1e-3 * (q - q_plain).norm());

  // Moving: the cvode plant with r evaluated at its state every grid step.
  const ResidualModel r = LoadResidualModel(o.residual.file);
  ResidualWorkspace ws = r.MakeWorkspace();
  CvodePlant cvode(nominal, o.cvode);
  TwinPlant moving(nominal, o);
  moving.Reset(moving.RestState(Eigen::Vector4d::Zero(), Command(0)));
  cvode.Reset(cvode.RestState(Eigen::Vector4d::Zero(), Command(0)));
  Eigen::VectorXd force(4), pseudo(4);
  for (int k = 0; k < 150; ++k) {
    ASSERT_EQ(moving.Step(0.01, Command(0.01 * k)), StepStatus::kOk);
    ChamberToPseudo(cvode.model(), cvode.pressures(), pseudo);
    r.Evaluate(cvode.q(), cvode.dq(), pseudo, ws, force);
    cvode.SetGeneralisedForce(force);
    ASSERT_EQ(cvode.Step(0.01, Command(0.01 * k)), StepStatus::kOk);
    EXPECT_EQ(moving.inner().q(), cvode.q()) << "step " << k;
  }
}

TEST(TwinPlant, AResidualOfAnotherArmIsRefusedNamingItsSizes) {
  TwinPlantOptions o = PartsOff();
  o.residual.enabled = true;
  o.residual.file =
      LinearResidualFile("twin_two_coordinate_residual", Eigen::VectorXd::Zero(2), Eigen::MatrixXd::Zero(2, 2));
  try {
    TwinPlant twin(ShippedArm("sopra_mirrored.yaml"), o);
    FAIL() << "accepted a residual of nq = 2";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("nq = 2"), std::string::npos) << e.what();
  }
  o.residual.file.clear();
  EXPECT_THROW(TwinPlant(ShippedArm("sopra_mirrored.yaml"), o), std::invalid_argument);
}


// The tip offset moves only the measured tip frame's position, by the quadratic of the measured
// q plus coloured noise of the stated σ: measured tip − kinematics of the measured q, over a long
// run, has the constant's mean and the noise's std; the rotations (what the estimator reads) and
// the other frames are those without the offset.
TEST(TwinPlant, TheTipOffsetIsTheQuadraticOfTheMeasuredQPlusItsNoise) {
  TwinPlantOptions o = PartsOff();
  o.measurement.enabled = true;
  o.measurement.dropout_rate_hz = 0;
  o.measurement.latency_s = 0;
  auto& t = o.measurement.tip_offset;
  t.enabled = true;
  t.x_m = t.y_m = t.z_m = Eigen::VectorXd::Zero(15);
  t.x_m[0] = 0.01;    // constant
  t.y_m[1] = -0.02;   // linear in q0
  t.z_m[5] = 0.05;    // q0²
  t.std_m = Eigen::Vector3d(0.004, 0.002, 0.003);
  t.correlation_time_s = Eigen::Vector3d(0.1, 0.1, 0.1);
  const ArmModel nominal = ShippedArm("sopra_mirrored.yaml");
  TwinPlant twin(nominal, o);
  TwinPlantOptions plain = o;
  plain.measurement.tip_offset.enabled = false;
  TwinPlant without(nominal, plain);
  twin.Reset(twin.RestState(Eigen::Vector4d::Zero(), Command(0)));
  without.Reset(without.RestState(Eigen::Vector4d::Zero(), Command(0)));
  ArmModel frames_arm = twin.model();
  ArmData data = frames_arm.MakeData();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sum2 = Eigen::Vector3d::Zero();
  const int n = 1200;
  for (int k = 0; k < n; ++k) {
    ASSERT_EQ(twin.Step(1.0 / 15, Command(k / 15.0)), StepStatus::kOk);
    ASSERT_EQ(without.Step(1.0 / 15, Command(k / 15.0)), StepStatus::kOk);
    const Measurement& a = twin.Measure();
    const Measurement& b = without.Measure();
    ASSERT_EQ(twin.measured_q(), without.measured_q()) << k;
    for (std::size_t f = 0; f + 1 < a.frames.size(); ++f)
      ASSERT_EQ(a.frames[f].matrix(), b.frames[f].matrix()) << k;
    ASSERT_EQ(a.frames.back().linear(), b.frames.back().linear()) << k;
    const Eigen::VectorXd& q = twin.measured_q();
    Kinematics(frames_arm, data, q);
    const Eigen::Vector3d g(0.01, -0.02 * q[0], 0.05 * q[0] * q[0]);
    const Eigen::Vector3d e = a.frames.back().translation() - data.tip - g;
    sum += e;
    sum2 += e.cwiseAbs2();
  }
  const Eigen::Vector3d mean = sum / n, std = (sum2 / n - mean.cwiseAbs2()).cwiseSqrt();
  for (int i = 0; i < 3; ++i) {
    // 1200 samples 0.067 s apart of a 0.1 s noise: ~400 independent ones.
    EXPECT_NEAR(mean[i], 0.0, 4 * t.std_m[i] / std::sqrt(400.0)) << i;
    EXPECT_NEAR(std[i], t.std_m[i], 0.1 * t.std_m[i]) << i;
  }
}

}  // namespace
}  // namespace softmpc
