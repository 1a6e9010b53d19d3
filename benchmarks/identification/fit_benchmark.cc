// Identification fit time as a function of log length: the valve fit (per chamber, six
// chambers) and the arm fit (equation error + multiple-shooting output error), on simulated
// logs of the nominal-model arm with ±25 % parameter mismatch, excitation from the generator,
// and sensor noise.
#include <benchmark/benchmark.h>

#include <map>
#include <random>

#include "identification/arm_fit.h"
#include "identification/excitation.h"
#include "identification/pressure_fit.h"
#include "identification/simulation.h"
#include "model/arm_data.h"

namespace softmpc {
namespace {

ArmParams Nominal() { return LoadArmParams(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml"); }

// One simulated 100 Hz log per length (s), built once.
const TimeSeriesLog& SimulatedLog(int seconds) {
  static std::map<int, TimeSeriesLog> cache;
  auto it = cache.find(seconds);
  if (it != cache.end()) return it->second;
  ArmParams truth = Nominal();
  for (auto& s : truth.segments) {
    s.stiffness_nm_per_rad *= 0.8;
    s.damping_nms_per_rad *= 1.25;
    s.actuation_gain_nm_per_pa *= 1.2;
  }
  ExcitationOptions eo;
  eo.duration_s = seconds;
  ExcitationSchedule sched = MakeExcitation(6, eo);
  TimeSeriesLog log;
  log.source = "simulated";
  log.time = sched.time;
  log.p_cmd = sched.pressures;
  const int n = log.size();
  Eigen::MatrixXd p(n, 6);
  for (int c = 0; c < 6; ++c)
    p.col(c) = SimulateValve(log.time, log.p_cmd.col(c), 0.0, 0.06, 0.04);
  ArmModel model = ArmModel::FromParams(truth);
  ArmData data = model.MakeData();
  Eigen::MatrixXd q, dq;
  SimulationOptions so;
  so.max_step_s = 0.002;
  SimulateArm(model, data, log.time, p, 0, n, Eigen::VectorXd::Zero(4), Eigen::VectorXd::Zero(4),
              so, &q, &dq);
  std::mt19937 rng(1);
  std::normal_distribution<double> nq(0, 1e-3), np(0, 200);
  log.q = q.unaryExpr([&](double v) { return v + nq(rng); });
  log.p_meas = p.unaryExpr([&](double v) { return v + np(rng); });
  log.piece_starts = {0};
  return cache.emplace(seconds, std::move(log)).first->second;
}

void BM_PressureFit(benchmark::State& state) {
  const TimeSeriesLog& log = SimulatedLog(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    PressureFitResult r = FitPressureDynamics({log});
    benchmark::DoNotOptimize(r.chambers.data());
  }
  state.counters["samples"] = log.size();
  state.counters["samples_per_s"] =
      benchmark::Counter(log.size(), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_PressureFit)->Arg(5)->Arg(10)->Arg(20)->Arg(40)->Unit(benchmark::kMillisecond);

void BM_ArmFit(benchmark::State& state) {
  const TimeSeriesLog& log = SimulatedLog(static_cast<int>(state.range(0)));
  const ArmParams nominal = Nominal();
  ArmFitOptions o;
  o.output_error = state.range(1) != 0;
  int windows = 0;
  for (auto _ : state) {
    ArmFitResult r = FitArmDynamics(nominal, {log}, o);
    windows = r.windows;
    benchmark::DoNotOptimize(r.segments.data());
  }
  state.counters["samples"] = log.size();
  state.counters["windows"] = windows;
  state.SetLabel(o.output_error ? "equation+output error" : "equation error only");
}
BENCHMARK(BM_ArmFit)
    ->ArgsProduct({{5, 10, 20, 40}, {0, 1}})
    ->ArgNames({"seconds", "output_error"})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

}  // namespace
}  // namespace softmpc
