// Plant step cost and real-time factor (simulated seconds per wall-clock second).
//
//   BM_CvodeStep/<dt in ms>                 one Step(dt) of CvodePlant (default tolerances)
//   BM_BulletStep/<dt in ms>/<links per segment>  one Step(dt) of BulletPlant (default substep)
// Counter `realtime_factor` = simulated s / wall s; `rhs_per_step` (CVODE) right-hand sides.
#include <benchmark/benchmark.h>

#include <cmath>

#include "plants/bullet_plant.h"
#include "plants/cvode_plant.h"

namespace softmpc {
namespace {

ArmModel Sopra() { return ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml"); }

// A moving command: the arm keeps swinging, so steps are not trivially at rest.
Eigen::VectorXd Command(double t) {
  Eigen::VectorXd p(6);
  p << 25000 + 20000 * std::sin(3 * t), 10000, 0, 0, 20000 + 15000 * std::sin(5 * t), 5000;
  return p;
}

void BM_CvodeStep(benchmark::State& state) {
  const double dt = state.range(0) * 1e-3;
  CvodePlant plant(Sopra());
  double simulated = 0;
  long steps = 0;
  const long rhs0 = plant.num_rhs_evaluations();
  for (auto _ : state) {
    benchmark::DoNotOptimize(plant.Step(dt, Command(plant.time())));
    simulated += dt;
    ++steps;
  }
  state.counters["realtime_factor"] = benchmark::Counter(simulated, benchmark::Counter::kIsRate);
  state.counters["rhs_per_step"] = static_cast<double>(plant.num_rhs_evaluations() - rhs0) / steps;
}
BENCHMARK(BM_CvodeStep)->Arg(10)->Arg(67)->Unit(benchmark::kMicrosecond);

void BM_BulletStep(benchmark::State& state) {
  const double dt = state.range(0) * 1e-3;
  BulletPlantOptions o;
  o.links_per_segment = static_cast<int>(state.range(1));
  BulletPlant plant(Sopra(), o);
  double simulated = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(plant.Step(dt, Command(plant.time())));
    simulated += dt;
  }
  state.counters["realtime_factor"] = benchmark::Counter(simulated, benchmark::Counter::kIsRate);
  state.counters["substeps_per_step"] = std::ceil(dt / o.substep_s - 1e-9);
}
BENCHMARK(BM_BulletStep)
    ->Args({10, 4})
    ->Args({10, 8})
    ->Args({10, 16})
    ->Args({67, 8})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace softmpc
