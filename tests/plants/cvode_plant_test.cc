// CvodePlant: physics invariants (energy, statics), actuator inside the ODE, mismatch, tip
// force, determinism and exact restore.
#include "plants/cvode_plant.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>

#include "model/actuation.h"
#include "model/arm_data.h"
#include "model/dynamics.h"
#include "model/kinematics.h"
#include "model/statics.h"

namespace softmpc {
namespace {

ArmModel Sopra() { return ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml"); }

double TotalEnergy(const CvodePlant& plant) {
  ArmData data = plant.model().MakeData();
  Dynamics(plant.model(), data, plant.q(), plant.dq());
  return ComputeEnergy(plant.model(), data, plant.q(), plant.dq()).total();
}

double RestEnergy(const ArmModel& model) {
  ArmData data = model.MakeData();
  const Eigen::VectorXd z = Eigen::VectorXd::Zero(model.nq());
  Dynamics(model, data, z, z);
  return ComputeEnergy(model, data, z, z).total();
}

TEST(CvodePlant, ConservesEnergyWithoutDampingAndInput) {
  CvodePlantOptions o;
  o.mismatch.damping_scale = 0;
  o.rtol = 1e-12;
  o.atol = 1e-14;
  CvodePlant plant(Sopra(), o);
  const Eigen::Vector4d q0(0.4, -0.3, 0.6, 0.2);
  plant.Reset(plant.RestState(q0, Eigen::VectorXd::Zero(6)));
  const double e0 = TotalEnergy(plant);
  const double swing = e0 - RestEnergy(plant.model());  // energy above the hanging rest state
  ASSERT_GT(swing, 1e-3);
  double worst = 0, max_speed = 0;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(6);
  for (int k = 0; k < 500; ++k) {  // 5 s
    ASSERT_EQ(plant.Step(0.01, zero), StepStatus::kOk);
    worst = std::max(worst, std::abs(TotalEnergy(plant) - e0) / swing);
    max_speed = std::max(max_speed, plant.dq().cwiseAbs().maxCoeff());
  }
  std::cout << "[ measured ] relative energy drift over 5 s: " << worst
            << " (E0 - E_rest = " << swing << " J, max |dq| = " << max_speed << " rad/s)\n";
  EXPECT_LT(worst, 1e-6);
  EXPECT_GT(max_speed, 1.0);  // it really swings
}

TEST(CvodePlant, EnergyDecreasesMonotonicallyWithDamping) {
  CvodePlantOptions o;
  o.rtol = 1e-10;
  o.atol = 1e-12;
  CvodePlant plant(Sopra(), o);
  plant.Reset(plant.RestState(Eigen::Vector4d(0.4, -0.3, 0.6, 0.2), Eigen::VectorXd::Zero(6)));
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(6);
  double prev = TotalEnergy(plant);
  const double e0 = prev, rest = RestEnergy(plant.model());
  for (int k = 0; k < 300; ++k) {  // 3 s
    ASSERT_EQ(plant.Step(0.01, zero), StepStatus::kOk);
    const double e = TotalEnergy(plant);
    EXPECT_LE(e, prev + 1e-9 * (e0 - rest)) << "step " << k;
    prev = e;
  }
  EXPECT_LT(prev - rest, 0.5 * (e0 - rest));  // and it really dissipates
}

TEST(CvodePlant, SettlesToTheStaticEquilibriumUnderConstantPressures) {
  const ArmModel model = Sopra();
  CvodePlantOptions o;
  o.rtol = 1e-10;
  o.atol = 1e-12;
  CvodePlant plant(model, o);
  Eigen::VectorXd p(6);
  p << 30000, 0, 10000, 0, 25000, 5000;
  for (int k = 0; k < 300; ++k) ASSERT_EQ(plant.Step(0.1, p), StepStatus::kOk);  // 30 s
  ArmData data = model.MakeData();
  Eigen::VectorXd u(4), q = Eigen::VectorXd::Zero(4);
  ChamberToPseudo(model, p, u);
  ASSERT_TRUE(SolveStaticEquilibrium(model, data, u, q).converged);
  std::cout << "[ measured ] |q_cvode - q_static| = " << (plant.q() - q).cwiseAbs().maxCoeff()
            << " rad, q_static = " << q.transpose() << "\n";
  EXPECT_GT(q.norm(), 0.1);
  EXPECT_LT((plant.q() - q).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_LT(plant.dq().cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((plant.pressures() - p).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(CvodePlant, SettlesToTheStaticEquilibriumWithSeveralSectionsPerSegment) {
  ArmParams params = Sopra().params();
  params.segments[0].sections = 3;
  params.segments[1].sections = 2;
  const ArmModel model = ArmModel::FromParams(params, "sopra 3+2 sections");
  CvodePlantOptions o;
  o.rtol = 1e-10;
  o.atol = 1e-12;
  o.mismatch.damping_scale = 3;
  CvodePlant plant(model, o);
  Eigen::VectorXd p(6);
  p << 0, 20000, 0, 15000, 0, 30000;
  for (int k = 0; k < 100; ++k) ASSERT_EQ(plant.Step(0.1, p), StepStatus::kOk);  // 10 s
  ArmData data = model.MakeData();
  Eigen::VectorXd u(4), q = Eigen::VectorXd::Zero(10);
  ChamberToPseudo(model, p, u);
  ASSERT_TRUE(SolveStaticEquilibrium(model, data, u, q).converged);
  EXPECT_GT(q.norm(), 0.1);
  EXPECT_LT((plant.q() - q).cwiseAbs().maxCoeff(), 1e-6) << plant.q().transpose() << "\n"
                                                         << q.transpose();
}

TEST(CvodePlant, ChamberPressureFollowsLagPlusDeadTimeInsideTheOde) {
  CvodePlantOptions o;
  o.valves.tau_s = 0.05;
  o.valves.dead_time_s = 0.037;  // not a multiple of the step
  o.rtol = 1e-10;
  CvodePlant plant(Sopra(), o);
  Eigen::VectorXd p = Eigen::VectorXd::Zero(6);
  p[1] = 40000;
  double worst = 0;
  for (int k = 1; k <= 30; ++k) {
    ASSERT_EQ(plant.Step(0.01, p), StepStatus::kOk);
    const double t = 0.01 * k;
    const double expected = t < 0.037 ? 0.0 : 40000 * (1 - std::exp(-(t - 0.037) / 0.05));
    worst = std::max(worst, std::abs(plant.Measure().chamber_pressures[1] - expected));
    EXPECT_EQ(plant.Measure().chamber_pressures[0], 0.0);
  }
  EXPECT_LT(worst, 40000 * 1e-7);
}

TEST(CvodePlant, RejectsNonFiniteCommandsAndClampsOutOfRange) {
  CvodePlant a(Sopra()), b(Sopra());
  Eigen::VectorXd p = Eigen::VectorXd::Constant(6, 20000);
  ASSERT_EQ(a.Step(0.05, p), StepStatus::kOk);
  ASSERT_EQ(b.Step(0.05, p), StepStatus::kOk);
  Eigen::VectorXd bad = p;
  bad[3] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(a.Step(0.05, bad), StepStatus::kCommandRejected);
  bad[3] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(a.Step(0.05, bad), StepStatus::kCommandRejected);
  ASSERT_EQ(b.Step(0.05, p), StepStatus::kOk);  // what "held" means
  ASSERT_EQ(b.Step(0.05, p), StepStatus::kOk);
  EXPECT_TRUE(a.q().allFinite());
  EXPECT_EQ(a.q(), b.q());
  EXPECT_EQ(a.pressures(), b.pressures());
  // Out of range: clamped to [0, p_max], identical to commanding the clamped values.
  CvodePlant c(Sopra()), d(Sopra());
  Eigen::VectorXd wild(6), clamped(6);
  wild << -1e5, 1e9, 30000, -1, 65000, 70000;
  clamped << 0, 65000, 30000, 0, 65000, 65000;
  ASSERT_EQ(c.Step(0.3, wild), StepStatus::kOk);
  ASSERT_EQ(d.Step(0.3, clamped), StepStatus::kOk);
  EXPECT_EQ(c.q(), d.q());
  EXPECT_LE(c.pressures().maxCoeff(), 65000.0);
  EXPECT_GE(c.pressures().minCoeff(), 0.0);
}

TEST(CvodePlant, IntegratorFailureIsAStatusAndLeavesTheStateUntouched) {
  CvodePlantOptions o;
  o.max_steps = 2;  // far too few for a 0.5 s step
  CvodePlant plant(Sopra(), o);
  plant.Reset(plant.RestState(Eigen::Vector4d(0.5, 0, 0, 0), Eigen::VectorXd::Zero(6)));
  const PlantState before = plant.state();
  EXPECT_EQ(plant.Step(0.5, Eigen::VectorXd::Constant(6, 30000)), StepStatus::kIntegratorFailure);
  EXPECT_FALSE(plant.last_error().empty());
  EXPECT_EQ(plant.time(), before.time_s);
  EXPECT_EQ(plant.state().values, before.values);
}

TEST(CvodePlant, MismatchScalesTheArm) {
  const ArmModel controller = Sopra();
  CvodePlantOptions o;
  o.mismatch.stiffness_scale = 2.0;
  o.mismatch.actuation_scale = 0.5;
  o.mismatch.mass_scale = 1.3;
  o.rtol = 1e-10;
  CvodePlant plant(controller, o);
  EXPECT_DOUBLE_EQ(plant.model().params().segments[1].stiffness_nm_per_rad,
                   2.0 * controller.params().segments[1].stiffness_nm_per_rad);
  EXPECT_DOUBLE_EQ(plant.model().params().segments[0].connector_mass_kg,
                   1.3 * controller.params().segments[0].connector_mass_kg);
  Eigen::VectorXd p(6);
  p << 40000, 0, 0, 0, 40000, 0;
  for (int k = 0; k < 300; ++k) ASSERT_EQ(plant.Step(0.1, p), StepStatus::kOk);
  Eigen::VectorXd u(4);
  ChamberToPseudo(controller, p, u);
  ArmData dc = controller.MakeData();
  Eigen::VectorXd q_ctrl = Eigen::VectorXd::Zero(4), q_plant = Eigen::VectorXd::Zero(4);
  ASSERT_TRUE(SolveStaticEquilibrium(controller, dc, u, q_ctrl).converged);
  ArmData dp = plant.model().MakeData();
  ASSERT_TRUE(SolveStaticEquilibrium(plant.model(), dp, u, q_plant).converged);
  EXPECT_LT((plant.q() - q_plant).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_GT((plant.q() - q_ctrl).cwiseAbs().maxCoeff(), 0.05);
}

TEST(CvodePlant, MismatchRunsOnADifferentArmFileResolvedNextToTheOptions) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "softmpc_cvode_mismatch_test";
  fs::create_directories(dir);
  ArmParams other = Sopra().params();
  other.segments[0].stiffness_nm_per_rad = 0.2;
  other.segments[1].mass_kg = 0.1;
  SaveArmParams(other, dir / "other_arm.yaml");
  {
    std::ofstream f(dir / "plant.yaml");
    f << "mismatch: {arm_file: other_arm.yaml, damping_scale: 2.0}\n";
  }
  const CvodePlantOptions o = LoadCvodePlantOptions(dir / "plant.yaml");
  CvodePlant plant(Sopra(), o);
  EXPECT_DOUBLE_EQ(plant.model().params().segments[0].stiffness_nm_per_rad, 0.2);
  EXPECT_DOUBLE_EQ(plant.model().params().segments[1].mass_kg, 0.1);
  EXPECT_DOUBLE_EQ(plant.model().params().segments[1].damping_nms_per_rad,
                   2.0 * other.segments[1].damping_nms_per_rad);
  fs::remove_all(dir);
}

TEST(CvodePlant, TipForceIsBalancedByTheArmAtRest) {
  const ArmModel model = Sopra();
  CvodePlantOptions o;
  o.rtol = 1e-10;
  CvodePlant plant(model, o);
  const Eigen::Vector3d f(0.3, -0.2, 0.1);
  plant.SetTipForce(f);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(6);
  for (int k = 0; k < 300; ++k) ASSERT_EQ(plant.Step(0.1, zero), StepStatus::kOk);
  ArmData data = model.MakeData();
  const Eigen::VectorXd q = plant.q();
  Kinematics(model, data, q);
  Dynamics(model, data, q, Eigen::VectorXd::Zero(4));
  const Eigen::VectorXd residual = model.K() * q + data.g - data.tip_jacobian.transpose() * f;
  EXPECT_GT(q.norm(), 0.1);
  EXPECT_LT(residual.cwiseAbs().maxCoeff(), 1e-7);
  // The force pushes the tip along it.
  EXPECT_GT(data.tip.x(), 0.02);
  EXPECT_LT(data.tip.y(), -0.01);
}

std::vector<Eigen::VectorXd> RunSeries(CvodePlant& plant, int steps, double dt, double t_switch) {
  std::vector<Eigen::VectorXd> series;
  Eigen::VectorXd p(6);
  for (int k = 0; k < steps; ++k) {
    const double t = plant.time();
    p << 20000 + 10000 * std::sin(7 * t), 0, 5000, t < t_switch ? 0.0 : 30000.0, 10000, 0;
    EXPECT_EQ(plant.Step(dt, p), StepStatus::kOk) << plant.last_error() << " t = " << t;
    const Measurement& m = plant.Measure();
    Eigen::VectorXd row(1 + 12 * 3 + 6);
    row[0] = m.time_s;
    for (int f = 0; f < 3; ++f) {
      row.segment<9>(1 + 12 * f) =
          Eigen::Map<const Eigen::Matrix<double, 9, 1>>(m.frames[f].linear().data());
      row.segment<3>(10 + 12 * f) = m.frames[f].translation();
    }
    row.tail(6) = m.chamber_pressures;
    series.push_back(row);
  }
  return series;
}

TEST(CvodePlant, SameSeedGivesIdenticalSeriesAndDifferentSeedsDiffer) {
  CvodePlantOptions o;
  o.sensor.position_noise_m = 5e-4;
  o.sensor.rotation_noise_rad = 5e-3;
  o.sensor.pressure_noise_pa = 200;
  o.sensor.seed = 1234;
  CvodePlant a(Sopra(), o), b(Sopra(), o);
  o.sensor.seed = 1235;
  CvodePlant c(Sopra(), o);
  const auto sa = RunSeries(a, 40, 1.0 / 15, 0.5), sb = RunSeries(b, 40, 1.0 / 15, 0.5),
             sc = RunSeries(c, 40, 1.0 / 15, 0.5);
  ASSERT_EQ(sa.size(), sb.size());
  for (size_t k = 0; k < sa.size(); ++k) EXPECT_EQ(sa[k], sb[k]) << k;
  EXPECT_NE(sa[10], sc[10]);
}

TEST(CvodePlant, RestoredStateContinuesExactlyAsTheOriginal) {
  CvodePlantOptions o;
  o.sensor.position_noise_m = 1e-3;
  o.sensor.rate_hz = 40;
  o.sensor.seed = 5;
  CvodePlant a(Sopra(), o);
  a.SetTipForce(Eigen::Vector3d(0.05, 0, 0));
  RunSeries(a, 30, 0.01,
            0.29);  // the command switch at 0.29 s is still in the delay line at 0.30 s
  const PlantState checkpoint = a.state();
  const auto original = RunSeries(a, 50, 0.01, 0.0);
  CvodePlant b(Sopra(), o);
  b.Reset(checkpoint);
  EXPECT_EQ(b.tip_force(), Eigen::Vector3d(0.05, 0, 0));
  const auto restored = RunSeries(b, 50, 0.01, 0.0);
  for (size_t k = 0; k < original.size(); ++k) ASSERT_EQ(original[k], restored[k]) << k;
  // A restored state is the same state.
  EXPECT_EQ(a.state().values, b.state().values);
  PlantState wrong = checkpoint;
  wrong.plant = "bullet";
  EXPECT_THROW(b.Reset(wrong), std::invalid_argument);
  wrong = checkpoint;
  wrong.values.conservativeResize(10);
  EXPECT_THROW(b.Reset(wrong), std::invalid_argument);
}

TEST(CvodePlant, MeasurementFramesAreTheModelsSegmentEnds) {
  const ArmModel model = Sopra();
  CvodePlant plant(model);
  const Eigen::Vector4d q(0.3, 0.1, -0.4, 0.2);
  plant.Reset(plant.RestState(q, Eigen::VectorXd::Zero(6)));
  const Measurement& m = plant.Measure();
  ArmData data = model.MakeData();
  Kinematics(model, data, q);
  ASSERT_EQ(m.frames.size(), 3u);
  EXPECT_TRUE(m.frames[0].isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_TRUE(m.frames[2].translation().isApprox(data.tip));
  EXPECT_EQ(m.q_true, Eigen::VectorXd(q));
  EXPECT_EQ(m.dq_true, Eigen::VectorXd::Zero(4));
}

}  // namespace
}  // namespace softmpc
