// The Riccati QP solver on the QPs the MPC solves in closed loop: each shipped dump
// (benchmarks/data/qp_*.dump, written by make_qp_dumps; docs/solver.md "QP dumps") re-solved
// QP by QP from its recorded starting point with the options it was solved with. Solver
// variants run in the same benchmark, QP by QP in rotated order, so that old and new are timed
// on the same machine state: `riccati` (the dump's options), `riccati_eigen` (the same with
// RiccatiQpOptions::small_kernels off: the factorisation's products by Eigen, as before issue
// 29's second round), `polish_refactor` (the same with RiccatiQpOptions::
// polish_reuse_factorization off: the polish factors its own system even when its guess has no
// active side, as before issue 29's third round), `no_polish` (the same without
// the active-set polish), `cold_init` (the same with RiccatiQpOptions::warm_initial_point
// kCold: the warm start's slacks and multipliers as a cold start's, s ≥ 1 and λ = 1, as before
// issue 29's fourth round), `fixed_tau` (the same with RiccatiQpOptions::warm_adaptive_boundary
// off: the small-μ attempt's fraction to the boundary 0.995, as before issue 29's fifth round),
// `condensed` (condensed_qp.h, its working set warm-started from the
// previous QP of the dump, as in the closed loop) and `condensed_cold` (no warm start). Counters
// per variant (prefix `<variant>_`): p50_us, p99_us, max_us of one Solve (wall clock),
// iterations_mean / iterations_max (interior-point iterations; 1 + working-set changes for the
// condensed variants), and agreement with the recorded result: objective_rel_max
// (|f − f_rec| / max(1, |f_rec|)), primal_max (max |x − x_rec|, scaled step variables) and
// status_mismatches, polished (QPs whose polish was accepted), restarted (Riccati: QPs whose
// small-μ start was restarted from the cold point); riccati_over_cold_init_p50 / _p99,
// riccati_over_fixed_tau_p50 / _p99,
// riccati_over_condensed_p50 / _p99, riccati_over_riccati_eigen_p50 / _p99 and
// riccati_over_polish_refactor_p50 / _p99: the
// ratios of the times (below 1: `riccati` is faster). `qps` is the number of
// QPs in the dump, each solved SOFTMPC_QP_REPEATS times (default 5) per variant.
//
//   qp_benchmark --benchmark_filter=robust_n7_circle
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "optimal_control/condensed_qp.h"
#include "optimal_control/qp_dump.h"

namespace softmpc {
namespace {

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5));
  return v[i];
}

// SOFTMPC_QP_VARIANTS: a comma-separated list of the variants to run (default all), e.g. for a
// profile of one of them. SOFTMPC_QP_WARM_MU0 / SOFTMPC_QP_WARM_SLACK_MIN: the `riccati`
// variant's RiccatiQpOptions::warm_mu0 / warm_slack_min (to measure the defaults' choice).
bool Selected(const std::string& name) {
  const char* env = std::getenv("SOFTMPC_QP_VARIANTS");
  if (!env || !*env) return true;
  const std::string list = std::string(",") + env + ",";
  return list.find("," + name + ",") != std::string::npos;
}

int Repeats() {
  const char* env = std::getenv("SOFTMPC_QP_REPEATS");
  return env ? std::max(1, std::atoi(env)) : 5;
}

const QpDump& Dump(const std::string& name) {
  static std::map<std::string, QpDump> dumps;
  auto it = dumps.find(name);
  if (it == dumps.end())
    it = dumps.emplace(name, ReadQpDump(SOFTMPC_SOURCE_DIR "/benchmarks/data/qp_" + name + ".dump"))
             .first;
  return it->second;
}

struct Variant {
  std::string name;
  std::unique_ptr<RiccatiQpSolver> riccati;      // one of the two
  std::unique_ptr<CondensedQpSolver> condensed;
  RiccatiQpSolution solution;
  std::vector<double> times_s, iterations;
  double objective_rel = 0, primal = 0;
  int status_mismatches = 0;
  int polished = 0;  // QPs whose polish was accepted (first repeat)
  int restarted = 0;  // Riccati: QPs whose small-μ warm start restarted cold (first repeat)
};

void BM_Replay(benchmark::State& state, const std::string& name) {
  const QpDump& dump = Dump(name);
  std::vector<Variant> variants;
  RiccatiQpOptions no_polish = dump.options;
  no_polish.polish = false;
  RiccatiQpOptions eigen_kernels = dump.options;
  eigen_kernels.small_kernels = false;
  RiccatiQpOptions polish_refactor = dump.options;
  polish_refactor.polish_reuse_factorization = false;
  RiccatiQpOptions cold_init = dump.options;
  cold_init.warm_initial_point = RiccatiQpOptions::InitialPoint::kCold;
  RiccatiQpOptions fixed_tau = dump.options;
  fixed_tau.warm_adaptive_boundary = false;
  CondensedQpOptions cold;
  cold.warm_start = false;
  auto riccati = [](const char* name, const RiccatiQpOptions& o) {
    Variant v;
    v.name = name;
    v.riccati = std::make_unique<RiccatiQpSolver>(o);
    return v;
  };
  auto condensed = [](const char* name, const CondensedQpOptions& o) {
    Variant v;
    v.name = name;
    v.condensed = std::make_unique<CondensedQpSolver>(o);
    return v;
  };
  auto add = [&](Variant v) {
    if (Selected(v.name)) variants.push_back(std::move(v));
  };
  RiccatiQpOptions options = dump.options;  // the new fields at their defaults
  if (const char* mu0 = std::getenv("SOFTMPC_QP_WARM_MU0")) options.warm_mu0 = std::atof(mu0);
  if (const char* s = std::getenv("SOFTMPC_QP_WARM_SLACK_MIN"))
    options.warm_slack_min = std::atof(s);
  add(riccati("riccati", options));
  add(riccati("riccati_eigen", eigen_kernels));
  add(riccati("polish_refactor", polish_refactor));
  add(riccati("no_polish", no_polish));
  add(riccati("cold_init", cold_init));
  add(riccati("fixed_tau", fixed_tau));
  add(condensed("condensed", CondensedQpOptions{}));
  add(condensed("condensed_cold", cold));
  using Clock = std::chrono::steady_clock;
  const int repeats = Repeats();
  for (auto _ : state) {
    for (Variant& v : variants) {
      v.times_s.clear(), v.iterations.clear();
      v.objective_rel = v.primal = 0, v.status_mismatches = 0, v.polished = 0, v.restarted = 0;
    }
    for (int rep = 0; rep < repeats; ++rep) {
      for (std::size_t i = 0; i < dump.records.size(); ++i) {
        const QpRecord& r = dump.records[i];
        for (std::size_t j = 0; j < variants.size(); ++j) {
          Variant& v = variants[(i + rep + j) % variants.size()];  // rotated order
          const auto t0 = Clock::now();
          if (v.riccati) ReplayQp(r, v.riccati.get(), &v.solution);
          else v.condensed->Solve(r.qp, &v.solution);
          const auto t1 = Clock::now();
          benchmark::DoNotOptimize(v.solution.objective);
          v.times_s.push_back(std::chrono::duration<double>(t1 - t0).count());
          v.iterations.push_back(v.solution.iterations);
          const QpAgreement a = CompareQp(r, v.solution);
          v.objective_rel = std::max(v.objective_rel, a.objective_rel);
          v.primal = std::max(v.primal, a.primal_abs);
          if (rep == 0) {
            v.status_mismatches += !a.status_equal, v.polished += v.solution.polished;
            v.restarted += v.solution.restarted;
          }
        }
      }
    }
  }
  for (const Variant& v : variants) {
    double mean = 0;
    for (double it : v.iterations) mean += it;
    mean = v.iterations.empty() ? 0 : mean / v.iterations.size();
    state.counters[v.name + "_p50_us"] = Quantile(v.times_s, 0.5) * 1e6;
    state.counters[v.name + "_p99_us"] = Quantile(v.times_s, 0.99) * 1e6;
    state.counters[v.name + "_max_us"] = Quantile(v.times_s, 1.0) * 1e6;
    state.counters[v.name + "_iterations_mean"] = mean;
    state.counters[v.name + "_iterations_max"] = Quantile(v.iterations, 1.0);
    state.counters[v.name + "_objective_rel_max"] = v.objective_rel;
    state.counters[v.name + "_primal_max"] = v.primal;
    state.counters[v.name + "_status_mismatches"] = v.status_mismatches;
    state.counters[v.name + "_polished"] = v.polished;
    if (v.riccati) state.counters[v.name + "_restarted"] = v.restarted;
  }
  auto find = [&](const std::string& name) -> const Variant* {
    for (const Variant& v : variants)
      if (v.name == name) return &v;
    return nullptr;
  };
  auto ratio = [&](const char* counter, const char* a, const char* b) {
    const Variant *va = find(a), *vb = find(b);
    if (!va || !vb) return;
    state.counters[std::string(counter) + "_p50"] =
        Quantile(va->times_s, 0.5) / Quantile(vb->times_s, 0.5);
    state.counters[std::string(counter) + "_p99"] =
        Quantile(va->times_s, 0.99) / Quantile(vb->times_s, 0.99);
  };
  ratio("riccati_over_condensed", "riccati", "condensed");
  ratio("riccati_over_riccati_eigen", "riccati", "riccati_eigen");
  ratio("riccati_over_polish_refactor", "riccati", "polish_refactor");
  ratio("riccati_over_cold_init", "riccati", "cold_init");
  ratio("riccati_over_fixed_tau", "riccati", "fixed_tau");
  state.counters["qps"] = static_cast<double>(dump.records.size());
}

BENCHMARK_CAPTURE(BM_Replay, robust_n7_circle, std::string("robust_n7_circle"))
    ->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Replay, robust_n7_square, std::string("robust_n7_square"))
    ->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Replay, pressure_n50_circle, std::string("pressure_n50_circle"))
    ->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace softmpc
