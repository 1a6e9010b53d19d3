// Writes the shipped QP dumps, benchmarks/data/qp_<scenario>.dump (docs/solver.md, "QP dumps"):
// each scenario's closed loop as controllers_benchmark runs it (the test harness's model-matched
// RK4 plant, 15 Hz, rti with its preparation phase, the Riccati QP solver whatever solver.qp's
// default), every QP dumped by the controller
// (solver.dump_qps_file), then every stride-th of them kept so the file stays small.
//
//   make_qp_dumps [OUT_DIR]        (default: the source tree's benchmarks/data)
#include <cstdio>
#include <filesystem>
#include <string>

#include "closed_loop.h"
#include "controllers/mpc_controller.h"
#include "controllers/mpc_options.h"
#include "model/arm_model.h"
#include "optimal_control/qp_dump.h"

namespace {

struct Scenario {
  const char* name;
  const char* type;
  int horizon;
  bool square;
  int stride;  ///< keep QPs 0, stride, 2·stride, … of the run
};

// The three scenarios of issue 29's solver comparison; strides keep each file ≤ 2 MB (about 8.7 kB
// per QP at N = 7, 39 kB at N = 50).
constexpr Scenario kScenarios[] = {
    {"robust_n7_circle", "robust_mpc", 7, false, 1},
    {"robust_n7_square", "robust_mpc", 7, true, 2},
    {"pressure_n50_circle", "pressure_mpc", 50, false, 3},
};

}  // namespace

int main(int argc, char** argv) {
  using namespace softmpc;
  const std::string out = argc > 1 ? argv[1] : SOFTMPC_SOURCE_DIR "/benchmarks/data";
  std::filesystem::create_directories(out);
  const ArmModel model = ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml");
  for (const Scenario& s : kScenarios) {
    const std::string path = out + "/qp_" + s.name + ".dump", full = path + ".full";
    MpcOptions o = DefaultMpcOptions(s.type, model);
    o.horizon = s.horizon;
    o.solver_type = "rti";
    o.sqp.split = true;
    o.sqp.dump_qps_file = full;
    o.sqp.qp_backend = "riccati";  // the dumps record the Riccati solver's results (solver.qp)
    testing::LoopOptions lo;
    lo.reference = s.square ? testing::Square() : testing::Circle(10.0);
    lo.duration_s = s.square ? 20.0 : 10.0;
    testing::LoopResult r;
    {
      MpcController c(model, o);
      r = testing::RunLoop(c, model, lo);
    }  // closes the dump
    const QpDump dump = ReadQpDump(full);
    const int n = static_cast<int>(dump.records.size());
    const std::string description =
        std::string(s.type) + " N = " + std::to_string(s.horizon) + ", " +
        (s.square ? "square (20 s)" : "circle (10 s)") + ", 15 Hz, rti split, RK4 plant: QPs 0, " +
        std::to_string(s.stride) + ", 2*" + std::to_string(s.stride) + ", ... of the run's " +
        std::to_string(n) + " (make_qp_dumps)";
    WriteQpDump(path, dump, s.stride, description);
    std::filesystem::remove(full);
    std::printf("%s: %d of %d QPs, %ld bytes (%d steps, RMSE %.1f mm, %ld fallbacks)\n",
                path.c_str(), (n + s.stride - 1) / s.stride, n,
                static_cast<long>(std::filesystem::file_size(path)), r.steps, r.rmse_m * 1e3,
                r.fallbacks);
  }
  return 0;
}
