// Solve latency of every controller over a closed-loop run — latency of the problems a real run
// poses, not of one repeated problem: the default circle (radius 0.1 m at z = −0.26 m, 10 s per
// turn) and the paper's unreachable square (0.24 m side at z = −0.24 m, 20 s per turn: its
// corners keep the pressure limits active), at 15 Hz, horizons N = 7, 15, 30, 50, each MPC with
// both back-ends in the same run (rti:0 Ipopt, rti:1 rti, rti:2 rti split into its preparation
// between steps and its feedback), so that their ratio is measured on the same machine state.
// Counters (ms): p50, p99, max of Compute() (wall clock: measurement to command); prepare_p99 of
// Prepare() and step_p50/p99/max of a whole step (its Compute plus the Prepare before it);
// after_1s_*: Compute's and the whole step's p99 and max without the run's first second; means
// of the split into model update, discretisation, DARE and solver; solver iterations per step
// (mean, max); the run's tracking RMSE (mm) and fallback count. The lab's controllers (BM_Lab)
// run at their own rates (osc 80 Hz, inverse_dynamics and curvature_pid 50 Hz). BM_MpcRate: the
// MPCs at 50 and 100 Hz with a 0.5 s preview, the dead time out of the state and in it (and out
// of it with the earlier QP kernels or the earlier warm starts).
// BM_Koopman: the Koopman MPC (koopman_mpc) step p50/p99 on the identified arm.
//
//   controllers_benchmark --benchmark_filter='robust.*circle'   (SOFTMPC_BENCH_TURNS=0.5: half;
//   SOFTMPC_BENCH_VALVES=1: the plant with the arm file's valves instead of ideal ones)
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <ctime>
#include <vector>

#include "closed_loop.h"
#include "controllers/factory.h"
#include "controllers/mpc_controller.h"
#include "controllers/quasi_static_controller.h"
#include "model/arm_model.h"

namespace softmpc {
namespace {

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5));
  return v[i];
}

double Turns() {
  const char* env = std::getenv("SOFTMPC_BENCH_TURNS");
  return env ? std::max(0.1, std::atof(env)) : 1.0;
}

void RunClosedLoop(benchmark::State& state, Controller& controller, const ArmModel& model,
                   bool square) {
  testing::LoopOptions lo;
  if (std::getenv("SOFTMPC_BENCH_VALVES")) {  // the plant's valves the arm file's (the MPCs' model)
    const auto& v = model.params().valves.front();
    lo.plant.tau_s = v.tau_s;
    lo.plant.dead_time_s = v.dead_time_s;
  }
  lo.reference = square ? testing::Square() : testing::Circle(10.0);
  lo.duration_s = (square ? 20.0 : 10.0) * Turns();
  std::vector<double> total, model_t, disc, dare, solver, iterations, times;
  lo.check = [&](int, const Controller& c, const Observation& obs, const Command&) {
    const auto& s = c.stats();
    times.push_back(obs.time_s);
    iterations.push_back(s.iterations);
    total.push_back(s.solve_time_s);
    model_t.push_back(s.model_time_s);
    disc.push_back(s.discretize_time_s);
    dare.push_back(s.dare_time_s);
    solver.push_back(s.solver_time_s);
  };
  testing::LoopResult r;
  double cpu_s = 0;
  for (auto _ : state) {
    total.clear(), model_t.clear(), disc.clear(), dare.clear(), solver.clear(), iterations.clear();
    times.clear();
    const std::clock_t c0 = std::clock();
    r = testing::RunLoop(controller, model, lo);
    cpu_s = double(std::clock() - c0) / CLOCKS_PER_SEC;
    benchmark::DoNotOptimize(r.rmse_m);
  }
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0 : s / v.size();
  };
  // With a preparation phase, step k's work is Compute(k) plus the Prepare before it.
  std::vector<double> prepare, whole = total;
  for (std::size_t k = 0; k < r.prepare_times_s.size(); ++k) {
    prepare.push_back(r.prepare_times_s[k]);
    if (k + 1 < whole.size()) whole[k + 1] += r.prepare_times_s[k];
  }
  state.counters["p50_ms"] = Quantile(total, 0.5) * 1e3;
  state.counters["p99_ms"] = Quantile(total, 0.99) * 1e3;
  state.counters["max_ms"] = Quantile(total, 1.0) * 1e3;
  state.counters["prepare_p99_ms"] = Quantile(prepare, 0.99) * 1e3;
  state.counters["step_p50_ms"] = Quantile(whole, 0.5) * 1e3;
  state.counters["step_p99_ms"] = Quantile(whole, 0.99) * 1e3;
  state.counters["step_max_ms"] = Quantile(whole, 1.0) * 1e3;
  // The same after the run's first second (its start: the first, cold step and the steps whose
  // measurement is too far from the plan's prediction to be prepared).
  std::vector<double> total_later, whole_later;
  for (std::size_t k = 0; k < total.size() && k < times.size(); ++k) {
    if (times[k] - times.front() < 1.0) continue;
    total_later.push_back(total[k]);
    whole_later.push_back(whole[k]);
  }
  state.counters["after_1s_p99_ms"] = Quantile(total_later, 0.99) * 1e3;
  state.counters["after_1s_max_ms"] = Quantile(total_later, 1.0) * 1e3;
  state.counters["after_1s_step_p99_ms"] = Quantile(whole_later, 0.99) * 1e3;
  state.counters["after_1s_step_max_ms"] = Quantile(whole_later, 1.0) * 1e3;
  state.counters["model_ms"] = mean(model_t) * 1e3;
  state.counters["discretize_ms"] = mean(disc) * 1e3;
  state.counters["dare_ms"] = mean(dare) * 1e3;
  state.counters["solver_ms"] = mean(solver) * 1e3;
  state.counters["iterations"] = mean(iterations);
  state.counters["iterations_max"] = Quantile(iterations, 1.0);
  state.counters["rmse_mm"] = r.rmse_m * 1e3;
  state.counters["fallbacks"] = static_cast<double>(r.fallbacks);
  state.counters["steps"] = static_cast<double>(total.size());
  // Process CPU per control step including the plant integration (wall-clock counters above
  // inflate on a loaded machine; compare with BM_QuasiStatic for the plant's share).
  state.counters["cpu_per_step_ms"] = total.empty() ? 0 : cpu_s / total.size() * 1e3;
}

const ArmModel& Sopra() {
  static const ArmModel model = ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml");
  return model;
}

// range(0): N; range(1): 0 ipopt, 1 rti, 2 rti with its preparation phase between steps
// (solver.split); range(2): 0 circle, 1 square.
void BM_Mpc(benchmark::State& state, const std::string& type) {
  MpcOptions o = DefaultMpcOptions(type, Sopra());
  o.horizon = static_cast<int>(state.range(0));
  o.solver_type = state.range(1) == 0 ? "ipopt" : "rti";
  o.sqp.split = state.range(1) == 2;
  if (type == "obstacle_mpc" || type == "soft_mpc")
    o.obstacles.centers = {Eigen::Vector3d(0.0, 0.1, -0.26)};
  if (type == "soft_mpc") {
    // The set finder runs offline, here in the constructor (not timed): spheres of the default
    // radius, the circle as its targets.
    const auto circle = testing::Circle(10.0);
    for (int i = 0; i < 36; ++i) o.soft.targets.push_back(circle(i * 10.0 / 36));
  }
  MpcController c(Sopra(), o);
  RunClosedLoop(state, c, Sopra(), state.range(2) == 1);
}

// At a rate r with a 0.5 s preview (N = r / 2), rti split: range(0) r in Hz; range(1) 0 the
// dead time out of the state (solver.dead_time: shift, shipped), 1 the delay line in it, 2 the
// shift with the Riccati QP's stage products by Eigen (RiccatiQpOptions::small_kernels off: the
// kernels before issue 29's second round, for old against new in one run), 3 the shift with
// the warm start's slacks and multipliers as a cold start's (RiccatiQpOptions::
// warm_initial_point kCold: the rule before issue 29's fourth round), 4 the shift as before
// issue 29's fifth round (RiccatiQpOptions::warm_adaptive_boundary off: the small-μ start's
// fixed fraction to the boundary; SqpOptions::qp_guess_initial_state off: every step QP from
// the zero step), 5 the shift with only the latter off (pressure_mpc has it off by default, so
// there form 5 is form 0). At 100 Hz the
// valves' 0.1 s is 10 steps: 12 states per stage against 48.
void BM_MpcRate(benchmark::State& state, const std::string& type) {
  MpcOptions o = DefaultMpcOptions(type, Sopra());
  o.period_s = 1.0 / static_cast<double>(state.range(0));
  o.horizon = static_cast<int>(state.range(0)) / 2;
  o.solver_type = o.sqp.type = "rti";
  o.sqp.split = true;
  o.sqp.dead_time = state.range(1) == 1 ? "delay_line" : "shift";
  o.sqp.qp.small_kernels = state.range(1) != 2;
  if (state.range(1) == 3) o.sqp.qp.warm_initial_point = RiccatiQpOptions::InitialPoint::kCold;
  if (state.range(1) == 4) o.sqp.qp.warm_adaptive_boundary = false;
  if (state.range(1) == 4 || state.range(1) == 5) o.sqp.qp_guess_initial_state = false;
  MpcController c(Sopra(), o);
  RunClosedLoop(state, c, Sopra(), false);
}

void Rates(benchmark::internal::Benchmark* b) {
  for (int rate : {50, 100})
    for (int form : {0, 5, 4, 3, 2, 1}) b->Args({rate, form});
  b->ArgNames({"hz", "form"})->Iterations(1)->Unit(benchmark::kMillisecond);
}

void BM_QuasiStatic(benchmark::State& state) {
  QuasiStaticController c(Sopra(), QuasiStaticOptions{});
  RunClosedLoop(state, c, Sopra(), false);
}

// The lab's feedback controllers (osc, inverse_dynamics, curvature_pid) at their own rates
// (config/controllers/<type>.yaml), on the circle and the square.
void BM_Lab(benchmark::State& state, const std::string& type) {
  std::unique_ptr<Controller> c = MakeControllerFromFile(
      std::string(SOFTMPC_SOURCE_DIR) + "/config/controllers/" + type + ".yaml", Sopra());
  RunClosedLoop(state, *c, Sopra(), state.range(0) == 1);
}

// The Koopman MPC (config/controllers/koopman_mpc.yaml: the lifted model fitted on data/sopra's
// fit logs, N = 10, 15 Hz) on the identified arm it was fitted with, circle and square.
void BM_Koopman(benchmark::State& state) {
  const ArmModel arm =
      ArmModel::FromYaml(std::string(SOFTMPC_SOURCE_DIR) + "/config/arms/sopra_identified.yaml");
  std::unique_ptr<Controller> c = MakeControllerFromFile(
      std::string(SOFTMPC_SOURCE_DIR) + "/config/controllers/koopman_mpc.yaml", arm);
  RunClosedLoop(state, *c, arm, state.range(0) == 1);
}

void Horizons(benchmark::internal::Benchmark* b) {
  for (int square : {0, 1})
    for (int n : {7, 15, 30, 50})
      for (int solver : {0, 1, 2}) b->Args({n, solver, square});
  b->ArgNames({"N", "rti", "square"})->Iterations(1)->Unit(benchmark::kMillisecond);
}

BENCHMARK_CAPTURE(BM_Mpc, robust_mpc, std::string("robust_mpc"))->Apply(Horizons);
BENCHMARK_CAPTURE(BM_Mpc, pressure_mpc, std::string("pressure_mpc"))->Apply(Horizons);
BENCHMARK_CAPTURE(BM_Mpc, obstacle_mpc, std::string("obstacle_mpc"))->Apply(Horizons);
BENCHMARK_CAPTURE(BM_Mpc, joint_mpc, std::string("joint_mpc"))->Apply(Horizons);
BENCHMARK_CAPTURE(BM_Mpc, soft_mpc, std::string("soft_mpc"))->Apply(Horizons);
BENCHMARK_CAPTURE(BM_MpcRate, robust_mpc, std::string("robust_mpc"))->Apply(Rates);
BENCHMARK_CAPTURE(BM_MpcRate, pressure_mpc, std::string("pressure_mpc"))->Apply(Rates);
BENCHMARK(BM_QuasiStatic)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Koopman)->ArgName("square")->DenseRange(0, 1)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Lab, osc, std::string("osc"))
    ->ArgName("square")->DenseRange(0, 1)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Lab, inverse_dynamics, std::string("inverse_dynamics"))
    ->ArgName("square")->DenseRange(0, 1)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Lab, curvature_pid, std::string("curvature_pid"))
    ->ArgName("square")->DenseRange(0, 1)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace softmpc
