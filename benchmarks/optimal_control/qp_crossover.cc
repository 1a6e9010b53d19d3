// Where the condensed active-set QP (condensed_qp.h) stops beating the Riccati interior point
// (riccati_qp.h): for each MPC and horizon N, the closed loop of make_qp_dumps (the test
// harness's RK4 plant, 15 Hz, rti with its preparation, DefaultMpcOptions with that horizon, the
// circle or the square) is run with the Riccati back-end and every QP dumped to a temporary file;
// each QP is then re-solved by both solvers in alternating order (riccati from the recorded start
// with the dump's options; condensed with its working set warm-started from the previous QP, as in
// the loop), SOFTMPC_QP_REPEATS times (default 5). Printed as a markdown table: condensed size
// (variables, auto's criterion), p50 / p99 µs of one Solve, the p50 ratio, mean iterations.
//
//   qp_crossover [DURATION_S]      (default 4 s of closed loop per row)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "closed_loop.h"
#include "controllers/mpc_controller.h"
#include "controllers/mpc_options.h"
#include "model/arm_model.h"
#include "optimal_control/condensed_qp.h"
#include "optimal_control/qp_backend.h"
#include "optimal_control/qp_dump.h"

namespace {

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5));
  return v[i];
}

}  // namespace

int main(int argc, char** argv) {
  using namespace softmpc;
  using Clock = std::chrono::steady_clock;
  const double duration_s = argc > 1 ? std::atof(argv[1]) : 4.0;
  const char* env = std::getenv("SOFTMPC_QP_REPEATS");
  const int repeats = env ? std::max(1, std::atoi(env)) : 5;
  const ArmModel model = ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml");
  const std::string path =
      (std::filesystem::temp_directory_path() / "softmpc_qp_crossover.dump").string();
  std::printf(
      "| MPC | reference | N | condensed variables | QPs | riccati p50 / p99 µs | condensed p50 / "
      "p99 "
      "µs | riccati / condensed (p50) | iterations riccati / condensed |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  struct Row {
    const char* type;
    bool square;  ///< the square (pressure limits active) instead of the circle
    std::vector<int> horizons;
  };
  const Row rows[] = {{"robust_mpc", false, {3, 5, 7, 10, 14, 20, 30, 40}},
                      {"robust_mpc", true, {7, 14, 20, 30, 40}},
                      {"pressure_mpc", false, {5, 7, 10, 14, 20, 30, 40, 50}},
                      {"soft_mpc", false, {5, 7, 10, 14, 20}}};
  for (const Row& row : rows) {
    for (int N : row.horizons) {
      MpcOptions o = DefaultMpcOptions(row.type, model);
      o.horizon = N;
      if (!(o.input_delay_s < N * o.period_s)) continue;  // the dead time must fit the horizon
      o.solver_type = "rti";
      o.sqp.split = true;
      o.sqp.qp_backend = "riccati";
      o.sqp.dump_qps_file = path;
      testing::LoopOptions lo;
      lo.reference = row.square ? testing::Square() : testing::Circle(10.0);
      lo.duration_s = duration_s;
      {
        MpcController c(model, o);
        testing::RunLoop(c, model, lo);
      }
      const QpDump dump = ReadQpDump(path);
      RiccatiQpSolver riccati(dump.options);
      CondensedQpSolver condensed;
      RiccatiQpSolution rs, cs;
      std::vector<double> tr, tc;
      double it_r = 0, it_c = 0;
      for (int rep = 0; rep < repeats; ++rep) {
        for (std::size_t i = 0; i < dump.records.size(); ++i) {
          const QpRecord& r = dump.records[i];
          for (int j = 0; j < 2; ++j) {
            const bool cond = (i + rep + j) % 2 == 1;
            const auto t0 = Clock::now();
            if (cond)
              condensed.Solve(r.qp, &cs);
            else
              ReplayQp(r, &riccati, &rs);
            const double t = std::chrono::duration<double>(Clock::now() - t0).count();
            (cond ? tc : tr).push_back(t * 1e6);
            (cond ? it_c : it_r) += cond ? cs.iterations : rs.iterations;
          }
        }
      }
      const double n = static_cast<double>(tr.size());
      std::printf("| %s | %s | %d | %d | %zu | %.0f / %.0f | %.0f / %.0f | %.2f | %.1f / %.1f |\n",
                  row.type, row.square ? "square" : "circle", N,
                  CondensedVariables(dump.records.front().qp), dump.records.size(),
                  Quantile(tr, 0.5), Quantile(tr, 0.99), Quantile(tc, 0.5), Quantile(tc, 0.99),
                  Quantile(tr, 0.5) / Quantile(tc, 0.5), it_r / n, it_c / n);
      std::fflush(stdout);
    }
  }
  std::filesystem::remove(path);
  return 0;
}
