// The learned residual's evaluation (model/residual_model.h): exact Jacobians, the file round
// trip, refusals of bad files naming file and key, and the residual as a term of the MPC's
// linear prediction model (model/linear_model.h).
#include "model/residual_model.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <set>
#include <fstream>
#include <random>
#include <regex>

#include "common/config_error.h"
#include "model/dynamics.h"
#include "model/linear_model.h"
#include "tests/model/test_arms.h"

namespace softmpc {
namespace {

using testing::MakeArm;
using testing::RandomVector;

std::filesystem::path TempDir() {
  const auto d = std::filesystem::temp_directory_path() /
                 ("softmpc_residual_model_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return d;
}

ResidualModel RandomPolynomial(int nq, int nu, int degree, std::mt19937_64& rng) {
  const int nz = 2 * nq + nu;
  ResidualFeatures f;
  f.monomials = AllMonomials(nz, degree);
  const int nf = f.size();
  Eigen::VectorXd scale = RandomVector(rng, nz, 1.0).cwiseAbs().array() + 0.5;
  return ResidualModel(nq, nu, f, RandomVector(rng, nz, 0.3), scale,
                       Eigen::MatrixXd::NullaryExpr(nq, nf, [&] { return RandomVector(rng, 1, 1.0)[0]; }),
                       RandomVector(rng, nq, 1.0).cwiseAbs());
}

ResidualModel RandomFourier(int nq, int nu, int m, std::mt19937_64& rng) {
  const int nz = 2 * nq + nu;
  ResidualFeatures f;
  f.type = "fourier";
  f.omega = Eigen::MatrixXd::NullaryExpr(m, nz, [&] { return RandomVector(rng, 1, 2.0)[0]; });
  f.phase = RandomVector(rng, m, 3.0);
  return ResidualModel(nq, nu, f, RandomVector(rng, nz, 0.3),
                       RandomVector(rng, nz, 1.0).cwiseAbs().array() + 0.5,
                       Eigen::MatrixXd::NullaryExpr(nq, m, [&] { return RandomVector(rng, 1, 1.0)[0]; }),
                       RandomVector(rng, nq, 1.0).cwiseAbs());
}

TEST(ResidualModel, MonomialsAreEveryProductUpToTheDegreeOnce) {
  // n + d choose d monomials; each sorted, none repeated.
  const auto m = AllMonomials(4, 3);
  EXPECT_EQ(m.size(), 35u);
  EXPECT_TRUE(m.front().empty());
  std::set<std::vector<int>> seen(m.begin(), m.end());
  EXPECT_EQ(seen.size(), m.size());
  for (const auto& e : m) EXPECT_TRUE(std::is_sorted(e.begin(), e.end()));
  EXPECT_EQ(AllMonomials(12, 2).size(), 91u);
}

TEST(ResidualModel, ValueIsTheWeightedFeaturesOfTheScaledInput) {
  // r = W φ(z) by hand for a small polynomial: φ = [1, z0, z1 z1], z = (x − o) / s.
  ResidualFeatures f;
  f.monomials = {{}, {0}, {1, 1}};
  const int nq = 1, nu = 1;  // x = [q, dq, u]
  Eigen::MatrixXd W(1, 3);
  W << 0.5, -2.0, 3.0;
  ResidualModel r(nq, nu, f, Eigen::Vector3d(0.1, 0.2, 1000), Eigen::Vector3d(2, 4, 1e4), W,
                  Eigen::VectorXd::Ones(1));
  auto ws = r.MakeWorkspace();
  Eigen::VectorXd out(1), q(1), dq(1), u(1);
  q << 0.5;
  dq << 1.0;
  u << 3000;
  Eigen::MatrixXd Jq, Jdq, Ju;
  r.Evaluate(q, dq, u, ws, out, &Jq, &Jdq, &Ju);
  const double z0 = (0.5 - 0.1) / 2, z1 = (1.0 - 0.2) / 4;
  EXPECT_DOUBLE_EQ(out[0], 0.5 - 2.0 * z0 + 3.0 * z1 * z1);
  EXPECT_DOUBLE_EQ(Jq(0, 0), -2.0 / 2);
  EXPECT_DOUBLE_EQ(Jdq(0, 0), 3.0 * 2 * z1 / 4);
  EXPECT_DOUBLE_EQ(Ju(0, 0), 0.0);
}

class ResidualJacobian : public ::testing::TestWithParam<std::string> {};

TEST_P(ResidualJacobian, MatchesCentralDifferences) {
  std::mt19937_64 rng(7);
  const int nq = 4, nu = 4;
  const ResidualModel r =
      GetParam() == "polynomial" ? RandomPolynomial(nq, nu, 3, rng) : RandomFourier(nq, nu, 40, rng);
  auto ws = r.MakeWorkspace();
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::VectorXd x(2 * nq + nu);
    x << RandomVector(rng, nq, 0.5), RandomVector(rng, nq, 1.0), RandomVector(rng, nu, 2.0);
    Eigen::VectorXd r0(nq), rp(nq), rm(nq);
    Eigen::MatrixXd Jq, Jdq, Ju;
    r.Evaluate(x.head(nq), x.segment(nq, nq), x.tail(nu), ws, r0, &Jq, &Jdq, &Ju);
    Eigen::MatrixXd J(nq, 2 * nq + nu), Jfd(nq, 2 * nq + nu);
    J << Jq, Jdq, Ju;
    const double h = 1e-6;
    for (int j = 0; j < x.size(); ++j) {
      Eigen::VectorXd xp = x, xm = x;
      xp[j] += h;
      xm[j] -= h;
      r.Evaluate(xp.head(nq), xp.segment(nq, nq), xp.tail(nu), ws, rp);
      r.Evaluate(xm.head(nq), xm.segment(nq, nq), xm.tail(nu), ws, rm);
      Jfd.col(j) = (rp - rm) / (2 * h);
    }
    EXPECT_LT((J - Jfd).cwiseAbs().maxCoeff(), 1e-6 * (1 + J.cwiseAbs().maxCoeff()))
        << "J\n" << J << "\nfinite differences\n" << Jfd;
    EXPECT_GT(J.cwiseAbs().maxCoeff(), 0.1);  // not a vacuous comparison
  }
}

INSTANTIATE_TEST_SUITE_P(Features, ResidualJacobian, ::testing::Values("polynomial", "fourier"));

class ResidualFile : public ::testing::TestWithParam<std::string> {};

TEST_P(ResidualFile, RoundTripsExactly) {
  std::mt19937_64 rng(3);
  ResidualModel r =
      GetParam() == "polynomial" ? RandomPolynomial(4, 4, 2, rng) : RandomFourier(4, 4, 30, rng);
  r.provenance_yaml = "arm: config/arms/sopra_identified.yaml\nlogs:\n  - a.csv\n  - b.csv\nseeds: [1, 2]";
  const auto file = TempDir() / ("round_trip_" + GetParam() + ".yaml");
  SaveResidualModel(r, file);
  const ResidualModel back = LoadResidualModel(file);
  EXPECT_EQ(back.nq(), r.nq());
  EXPECT_EQ(back.nu(), r.nu());
  EXPECT_EQ(back.features().type, r.features().type);
  EXPECT_EQ(back.features().monomials, r.features().monomials);
  EXPECT_EQ(back.features().omega, r.features().omega);
  EXPECT_EQ(back.features().phase, r.features().phase);
  EXPECT_EQ(back.input_offset(), r.input_offset());
  EXPECT_EQ(back.input_scale(), r.input_scale());
  EXPECT_EQ(back.weights(), r.weights());
  EXPECT_EQ(back.std_nm(), r.std_nm());
  EXPECT_NE(back.provenance_yaml.find("b.csv"), std::string::npos) << back.provenance_yaml;
  EXPECT_NE(back.provenance_yaml.find("seeds"), std::string::npos) << back.provenance_yaml;
  // And written again, the same text.
  EXPECT_EQ(ResidualModelYaml(back), ResidualModelYaml(LoadResidualModel(file)));
}

INSTANTIATE_TEST_SUITE_P(Features, ResidualFile, ::testing::Values("polynomial", "fourier"));

// A valid file with one line replaced; the load must fail naming the file and the key.
struct BadCase {
  const char* name;
  const char* from;  // regex on the valid text
  const char* to;
  const char* key;   // expected in the message
};

TEST(ResidualFile, BadFilesAreRefusedWithFileAndKey) {
  ResidualFeatures f;
  f.monomials = {{}, {0}, {1, 2}};
  Eigen::MatrixXd W(1, 3);
  W << 1, 2, 3;
  const ResidualModel r(1, 1, f, Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 1, 1), W,
                        Eigen::VectorXd::Ones(1));
  const std::string good = ResidualModelYaml(r);
  const auto dir = TempDir();
  {
    const auto file = dir / "good.yaml";
    std::ofstream(file) << good;
    EXPECT_NO_THROW(LoadResidualModel(file));
  }
  const BadCase cases[] = {
      {"scale_zero", R"(input_scale: \[1, 1, 1\])", "input_scale: [1, 0, 1]", "residual.input_scale"},
      {"scale_short", R"(input_scale: \[1, 1, 1\])", "input_scale: [1, 1]", "residual.input_scale"},
      {"weights_row", R"(- \[1, 2, 3\])", "- [1, 2]", "residual.weights[0]"},
      {"weights_text", R"(- \[1, 2, 3\])", "- [1, x, 3]", "residual.weights[0][1]"},
      {"monomial_index", R"(\[1, 2\]\])", "[1, 3]]", "residual.features.monomials[2][1]"},
      {"feature_type", "type: polynomial", "type: spline", "residual.features.type"},
      {"unknown_key", "nu: 1", "nu: 1\n  extra_key: 3", "residual.extra_key"},
      {"std_negative", R"(std_nm: \[1\])", "std_nm: [-1]", "residual.std_nm"},
      {"missing_weights", R"(  weights:\n    - \[1, 2, 3\]\n)", "", "residual.weights"},
      {"nq_zero", "nq: 1", "nq: 0", "residual.nq"},
  };
  for (const BadCase& c : cases) {
    const std::string text = std::regex_replace(good, std::regex(c.from), c.to);
    ASSERT_NE(text, good) << c.name << ": the pattern did not match";
    const auto file = dir / (std::string(c.name) + ".yaml");
    std::ofstream(file) << text;
    try {
      LoadResidualModel(file);
      ADD_FAILURE() << c.name << ": accepted";
    } catch (const ConfigError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(file.string()), std::string::npos) << c.name << ": " << what;
      EXPECT_NE(what.find(c.key), std::string::npos) << c.name << ": " << what;
    }
  }
  // A missing file names itself.
  try {
    LoadResidualModel(dir / "absent.yaml");
    ADD_FAILURE() << "absent file accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("absent.yaml"), std::string::npos) << e.what();
  }
}

// The residual in the MPC's prediction model: Linearize with a residual differs from Linearize
// without it by exactly the residual's first-order expansion divided by B: for a residual linear
// in its inputs (degree 1), the change of ẋ = A_c x + B_c u + w at ANY (x, u) is [0; B⁻¹ r(x, u)]
// (B at the linearisation state), and the zero residual changes nothing, bit for bit.
class ResidualLinearModel : public ::testing::TestWithParam<bool> {};

TEST_P(ResidualLinearModel, AddsTheResidualsExpansionToTheQddotRows) {
  const bool pressure_states = GetParam();
  const ArmModel model = MakeArm(2, 2);
  const int nq = model.nq(), nu = model.nu();
  std::mt19937_64 rng(11);
  auto residual = std::make_shared<ResidualModel>(RandomPolynomial(nq, nu, 1, rng));
  ArmData data = model.MakeData();
  const Eigen::VectorXd q0 = RandomVector(rng, nq, 0.3), dq0 = RandomVector(rng, nq, 0.5),
                        u0 = RandomVector(rng, nu, 2e4);
  UpdateModel(model, data, q0, dq0);
  LinearModelOptions plain;
  plain.pressure_states = pressure_states;
  plain.linearize_gravity = true;
  LinearModelOptions with = plain;
  with.residual = residual;
  LinearModelWorkspace ws_plain(model, plain), ws_with(model, with);
  LinearModel a, b;
  Linearize(model, data, ws_plain, &a);
  Linearize(model, data, u0, ws_with, &b);
  const Eigen::MatrixXd Binv = data.B.inverse();
  auto ws = residual->MakeWorkspace();
  for (int trial = 0; trial < 4; ++trial) {
    const Eigen::VectorXd q = RandomVector(rng, nq, 0.5), dq = RandomVector(rng, nq, 1.0),
                          u = RandomVector(rng, nu, 3e4);
    Eigen::VectorXd x(b.nx());
    x.head(nq) = q;
    x.segment(nq, nq) = dq;
    Eigen::VectorXd input(nu);
    if (pressure_states) {
      x.tail(nu) = u;
      input.setZero();
    } else {
      input = u;
    }
    const Eigen::VectorXd change = (b.Ac - a.Ac) * x + (b.Bc - a.Bc) * input + (b.wc - a.wc);
    Eigen::VectorXd r(nq);
    residual->Evaluate(q, dq, u, ws, r);
    Eigen::VectorXd expected = Eigen::VectorXd::Zero(b.nx());
    expected.segment(nq, nq) = Binv * r;
    EXPECT_LT((change - expected).cwiseAbs().maxCoeff(), 1e-9 * (1 + expected.cwiseAbs().maxCoeff()))
        << "change " << change.transpose() << "\nexpected " << expected.transpose();
    EXPECT_GT(expected.cwiseAbs().maxCoeff(), 1e-3);
  }
  // The zero residual: the same matrices, bit for bit.
  LinearModelOptions zero = plain;
  zero.residual = std::make_shared<ResidualModel>(ResidualModel::Zero(nq, nu));
  LinearModelWorkspace ws_zero(model, zero);
  LinearModel c;
  Discretize(model, data, u0, 0.05, ws_zero, &c);
  Discretize(model, data, 0.05, ws_plain, &a);
  EXPECT_EQ(c.Ac, a.Ac);
  EXPECT_EQ(c.Bc, a.Bc);
  EXPECT_EQ(c.wc, a.wc);
  EXPECT_EQ(c.Ad, a.Ad);
  EXPECT_EQ(c.Bd, a.Bd);
  EXPECT_EQ(c.wd, a.wd);
}

INSTANTIATE_TEST_SUITE_P(PressureStates, ResidualLinearModel, ::testing::Values(false, true));

TEST(ResidualLinearModel, AResidualOfAnotherArmIsRefused) {
  const ArmModel model = MakeArm(2, 1);
  LinearModelOptions o;
  o.residual = std::make_shared<ResidualModel>(ResidualModel::Zero(model.nq() + 2, model.nu()));
  EXPECT_THROW(LinearModelWorkspace(model, o), std::invalid_argument);
}

}  // namespace
}  // namespace softmpc
