// `model: {residual: FILE}` in every MPC type: a zero residual gives exactly the commands of the
// MPC without one (closed loop, bit for bit), a nonzero one changes them (each type reads it
// into its prediction model), and bad values are refused at the key.
#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "../common/arm_fixtures.h"
#include "../common/mpc_fixtures.h"
#include "closed_loop.h"
#include "common/config_error.h"
#include "controllers/mpc_controller.h"
#include "model/residual_model.h"

namespace softmpc {
namespace {

using testing::ShippedArm;
using testing::ShippedControllerFile;

std::filesystem::path TempDir() {
  const auto d = std::filesystem::temp_directory_path() /
                 ("softmpc_residual_mpc_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return d;
}

MpcOptions Options(const std::string& type, const ArmModel& model, const std::string& residual) {
  const std::string file = ShippedControllerFile(type);
  YAML::Node node = YAML::LoadFile(file);
  if (!residual.empty()) node["model"]["residual"] = residual;
  return LoadMpcOptions(type, model, node, file);
}

std::vector<Eigen::VectorXd> RunCommands(const ArmModel& model, const MpcOptions& o, double duration_s) {
  MpcController c(model, o);
  testing::LoopOptions lo;
  lo.reference = testing::Circle(4.0);
  lo.duration_s = duration_s;
  lo.plant.tau_s = model.params().valves.front().tau_s;
  lo.plant.dead_time_s = model.params().valves.front().dead_time_s;
  std::vector<Eigen::VectorXd> u;
  lo.check = [&](int, const Controller&, const Observation&, const Command& cmd) {
    u.push_back(cmd.chamber_pressures);
  };
  testing::RunLoop(c, model, lo);
  return u;
}

class ResidualMpc : public ::testing::TestWithParam<std::string> {};

TEST_P(ResidualMpc, ZeroResidualGivesExactlyTheCommandsWithoutOne) {
  const ArmModel model = ShippedArm("sopra.yaml");
  const auto dir = TempDir();
  const std::string zero = (dir / "zero.yaml").string();
  SaveResidualModel(ResidualModel::Zero(model.nq(), model.nu()), zero);
  // A constant generalised force of 0.02 N m on every coordinate (about 5 % of the actuation at
  // 10 kPa): the MPC must plan against it.
  ResidualFeatures f;
  f.monomials = {{}};
  const int nz = 2 * model.nq() + model.nu();
  const std::string force = (dir / "force.yaml").string();
  SaveResidualModel(ResidualModel(model.nq(), model.nu(), f, Eigen::VectorXd::Zero(nz),
                                  Eigen::VectorXd::Ones(nz),
                                  Eigen::MatrixXd::Constant(model.nq(), 1, 0.02),
                                  Eigen::VectorXd::Zero(model.nq())),
                    force);
  const double duration = GetParam() == "soft_mpc" ? 1.5 : 3.0;
  const MpcOptions plain = Options(GetParam(), model, "");
  const MpcOptions with_zero = Options(GetParam(), model, zero);
  ASSERT_TRUE(with_zero.residual);
  EXPECT_FALSE(plain.residual);
  const auto a = RunCommands(model, plain, duration);
  const auto b = RunCommands(model, with_zero, duration);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GT(a.size(), 10u);
  for (size_t k = 0; k < a.size(); ++k)
    ASSERT_EQ(a[k], b[k]) << "step " << k << ": " << a[k].transpose() << " vs "
                          << b[k].transpose();
  const auto c = RunCommands(model, Options(GetParam(), model, force), duration);
  ASSERT_EQ(a.size(), c.size());
  double change = 0;
  for (size_t k = 0; k < a.size(); ++k) change = std::max(change, (a[k] - c[k]).cwiseAbs().maxCoeff());
  EXPECT_GT(change, 100.0) << "a residual force of 0.02 N m changed no command by 100 Pa";
}

INSTANTIATE_TEST_SUITE_P(Types, ResidualMpc,
                         ::testing::Values("robust_mpc", "pressure_mpc", "obstacle_mpc",
                                           "joint_mpc", "soft_mpc"));

TEST(ResidualMpcOptions, BadResidualsAreRefusedAtTheKey) {
  const ArmModel model = ShippedArm("sopra.yaml");
  const auto dir = TempDir();
  auto refused = [&](const std::string& residual, const std::string& expect) {
    try {
      Options("robust_mpc", model, residual);
      ADD_FAILURE() << residual << " accepted";
    } catch (const ConfigError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(expect), std::string::npos) << what;
    }
  };
  refused((dir / "absent.yaml").string(), "model.residual");
  const std::string other = (dir / "other_arm.yaml").string();
  SaveResidualModel(ResidualModel::Zero(model.nq() + 2, model.nu()), other);
  refused(other, "model.residual");
  // A bad file names that file and its key.
  const std::string bad = (dir / "bad.yaml").string();
  std::ofstream(bad) << "residual: {nq: 4, nu: 4}\n";
  refused(bad, "bad.yaml");
  refused(bad, "residual.features");
}

}  // namespace
}  // namespace softmpc
