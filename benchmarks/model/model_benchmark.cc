// Model update latency for 2, 4 and 8 segments (one PCC section each, SoPrA segments repeated).
#include <benchmark/benchmark.h>

#include <random>

#include "model/dynamics.h"
#include "model/kinematics.h"
#include "model/linear_model.h"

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

std::vector<Eigen::VectorXd> States(int n, int count) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> d(-0.8, 0.8);
  std::vector<Eigen::VectorXd> out;
  for (int i = 0; i < count; ++i) {
    Eigen::VectorXd v(n);
    for (int j = 0; j < n; ++j) v(j) = d(rng);
    out.push_back(v);
  }
  return out;
}

void BM_FullModelUpdate(benchmark::State& state) {
  const ArmModel model = MakeArm(static_cast<int>(state.range(0)));
  ArmData data = model.MakeData();
  const auto qs = States(model.nq(), 64), dqs = States(model.nq(), 64);
  std::size_t i = 0;
  for (auto _ : state) {
    UpdateModel(model, data, qs[i % 64], dqs[i % 64]);  // B, c, g, frames, J
    benchmark::DoNotOptimize(data.B.data());
    ++i;
  }
  state.counters["nq"] = model.nq();
}
BENCHMARK(BM_FullModelUpdate)->Arg(2)->Arg(4)->Arg(8)->Unit(benchmark::kMicrosecond);

void BM_LinearizeDiscretize(benchmark::State& state) {
  const ArmModel model = MakeArm(static_cast<int>(state.range(0)));
  ArmData data = model.MakeData();
  LinearModelOptions options;
  options.pressure_states = state.range(1) != 0;
  LinearModelWorkspace ws(model, options);
  LinearModel lin;
  const auto qs = States(model.nq(), 1), dqs = States(model.nq(), 1);
  UpdateModel(model, data, qs[0], dqs[0]);
  for (auto _ : state) {
    Discretize(model, data, 1.0 / 15.0, ws, &lin);
    benchmark::DoNotOptimize(lin.Ad.data());
  }
  state.counters["nx"] = lin.nx();
}
BENCHMARK(BM_LinearizeDiscretize)
    ->ArgsProduct({{2, 4, 8}, {0, 1}})
    ->ArgNames({"segments", "pressure_states"})
    ->Unit(benchmark::kMicrosecond);

// The zero-order hold's exponential of the 2-segment arm's linearisation over 1/15 s, as the
// full (n + p)² exponential (form 0) and as its block form (form 1) in the same run: p = 9 is
// the MPC's discretisation ([B E w], robust_mpc with its disturbance input), p = 4 the tube lag
// check's valve-augmented model (n = 12).
void BM_HoldExponential(benchmark::State& state) {
  const ArmModel model = MakeArm(2);
  ArmData data = model.MakeData();
  LinearModelOptions options;
  options.pressure_states = state.range(0) == 4;
  LinearModelWorkspace ws(model, options);
  LinearModel lin;
  UpdateModel(model, data, States(model.nq(), 1)[0], States(model.nq(), 1)[0]);
  Linearize(model, data, ws, &lin);
  const int n = lin.nx(), p = static_cast<int>(state.range(0));
  const double ts = 1.0 / 15.0;
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n + p, n + p), out, E, H;
  M.topLeftCorner(n, n) = lin.Ac * ts;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int j = 0; j < p; ++j)
    for (int i = 0; i < n; ++i) M(i, n + j) = (i < n / 2 ? 0.0 : normal(rng)) * ts;
  MatrixExponentialWorkspace exp_ws;
  const bool block = state.range(1) == 1;
  for (auto _ : state) {
    if (block) {
      exp_ws.ComputeAugmented(M.topLeftCorner(n, n), M.topRightCorner(n, p), &E, &H);
      benchmark::DoNotOptimize(H.data());
    } else {
      exp_ws.Compute(M, &out);
      benchmark::DoNotOptimize(out.data());
    }
  }
  state.counters["n"] = n;
}
BENCHMARK(BM_HoldExponential)
    ->ArgsProduct({{9, 4}, {0, 1}})
    ->ArgNames({"p", "block"})
    ->Unit(benchmark::kMicrosecond);

void BM_KinematicsWithJacobian(benchmark::State& state) {
  const ArmModel model = MakeArm(static_cast<int>(state.range(0)));
  ArmData data = model.MakeData();
  const auto qs = States(model.nq(), 64);
  std::size_t i = 0;
  for (auto _ : state) {
    Kinematics(model, data, qs[i % 64]);
    benchmark::DoNotOptimize(data.tip_jacobian.data());
    ++i;
  }
}
BENCHMARK(BM_KinematicsWithJacobian)->Arg(2)->Arg(4)->Arg(8)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace softmpc
