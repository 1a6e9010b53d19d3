// The learned residual's cost per MPC step (model/residual_model.h): its value and Jacobians at
// one state (what Linearize asks for once per step), and Linearize + Discretize with and
// without it, for 2, 4 and 8 segments (nq = nu = 2 per segment) and the fit's default features
// (polynomial degree 2) and 200 random Fourier features.
#include <benchmark/benchmark.h>

#include <memory>
#include <random>

#include "model/dynamics.h"
#include "model/linear_model.h"
#include "model/residual_model.h"

namespace softmpc {
namespace {

ArmModel MakeArm(int segments) {
  ArmParams p = LoadArmParams(std::string(SOFTMPC_SOURCE_DIR) + "/config/arms/sopra.yaml");
  std::vector<SegmentParams> segs;
  for (int s = 0; s < segments; ++s) segs.push_back(p.segments[s % 2]);
  p.segments = segs;
  p.valves.assign(3 * segments, p.valves[0]);
  return ArmModel::FromParams(p, "benchmark arm");
}

// features 0: polynomial degree 2; 1: 200 Fourier features. Random weights.
ResidualModel MakeResidual(int nq, int nu, int kind) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  const int nz = 2 * nq + nu;
  ResidualFeatures f;
  if (kind == 0) {
    f.monomials = AllMonomials(nz, 2);
  } else {
    f.type = "fourier";
    f.omega = Eigen::MatrixXd::NullaryExpr(200, nz, [&] { return n(rng); });
    f.phase = Eigen::VectorXd::NullaryExpr(200, [&] { return n(rng); });
  }
  return ResidualModel(nq, nu, f, Eigen::VectorXd::Zero(nz), Eigen::VectorXd::Ones(nz),
                       Eigen::MatrixXd::NullaryExpr(nq, f.size(), [&] { return 1e-3 * n(rng); }),
                       Eigen::VectorXd::Ones(nq));
}

void BM_ResidualValueAndJacobian(benchmark::State& state) {
  const int segments = static_cast<int>(state.range(0));
  const int nq = 2 * segments, nu = 2 * segments;
  const ResidualModel r = MakeResidual(nq, nu, static_cast<int>(state.range(1)));
  ResidualWorkspace ws = r.MakeWorkspace();
  Eigen::VectorXd q = Eigen::VectorXd::Constant(nq, 0.1), dq = Eigen::VectorXd::Constant(nq, 0.2),
                  u = Eigen::VectorXd::Constant(nu, 1e4), out(nq);
  Eigen::MatrixXd Jq(nq, nq), Jdq(nq, nq), Ju(nq, nu);
  for (auto _ : state) {
    r.Evaluate(q, dq, u, ws, out, &Jq, &Jdq, &Ju);
    benchmark::DoNotOptimize(Ju.data());
  }
  state.counters["features"] = r.num_features();
}
BENCHMARK(BM_ResidualValueAndJacobian)
    ->ArgsProduct({{2, 4, 8}, {0, 1}})
    ->ArgNames({"segments", "fourier"})
    ->Unit(benchmark::kMicrosecond);

// range(1): −1 no residual, 0 polynomial degree 2, 1 Fourier (200).
void BM_LinearizeDiscretizeWithResidual(benchmark::State& state) {
  const ArmModel model = MakeArm(static_cast<int>(state.range(0)));
  ArmData data = model.MakeData();
  LinearModelOptions options;
  options.linearize_gravity = true;
  if (state.range(1) >= 0)
    options.residual = std::make_shared<ResidualModel>(
        MakeResidual(model.nq(), model.nu(), static_cast<int>(state.range(1))));
  LinearModelWorkspace ws(model, options);
  LinearModel lin;
  const Eigen::VectorXd q = Eigen::VectorXd::Constant(model.nq(), 0.1),
                        dq = Eigen::VectorXd::Constant(model.nq(), 0.2),
                        u = Eigen::VectorXd::Constant(model.nu(), 1e4);
  UpdateModel(model, data, q, dq);
  for (auto _ : state) {
    Discretize(model, data, u, 1.0 / 15.0, ws, &lin);
    benchmark::DoNotOptimize(lin.Ad.data());
  }
}
BENCHMARK(BM_LinearizeDiscretizeWithResidual)
    ->ArgsProduct({{2, 4, 8}, {-1, 0, 1}})
    ->ArgNames({"segments", "residual"})
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace softmpc
