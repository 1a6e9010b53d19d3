// solver.dump_qps_file: a closed loop of robust_mpc (rti with its preparation phase) dumps every
// QP its structured back-end solves, and replaying the dump QP by QP from the recorded starting
// points gives the recorded results (the Riccati solver is deterministic). Off by default.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "closed_loop.h"
#include "controllers/mpc_controller.h"
#include "controllers/mpc_options.h"
#include "model/arm_model.h"
#include "optimal_control/qp_dump.h"

namespace softmpc {
namespace {

const ArmModel& Sopra() {
  static const ArmModel model = ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml");
  return model;
}

TEST(QpDumpClosedLoopTest, ReplayingAFreshDumpGivesTheRecordedResults) {
  const std::string path =
      (std::filesystem::path(::testing::TempDir()) / "closed_loop_qps.dump").string();
  std::filesystem::remove(path);
  MpcOptions o = DefaultMpcOptions("robust_mpc", Sopra());
  EXPECT_EQ(o.sqp.dump_qps_file, "");  // off by default
  o.sqp.dump_qps_file = path;
  o.sqp.qp_backend = "riccati";  // replayed with the Riccati solver below (iterations and all)
  testing::LoopOptions lo;
  lo.reference = testing::Square();
  lo.duration_s = 3.0;  // to the first corner: active pressure limits
  testing::LoopResult r;
  {
    MpcController c(Sopra(), o);
    r = testing::RunLoop(c, Sopra(), lo);
  }
  const QpDump dump = ReadQpDump(path);
  ASSERT_GE(static_cast<int>(dump.records.size()), r.steps);  // ≥ one QP per step
  EXPECT_EQ(dump.options.tolerance, o.sqp.qp.tolerance);
  EXPECT_EQ(dump.options.max_iterations, o.sqp.qp.max_iterations);
  RiccatiQpSolver solver(dump.options);
  RiccatiQpSolution s;
  for (std::size_t i = 0; i < dump.records.size(); ++i) {
    const QpRecord& rec = dump.records[i];
    EXPECT_EQ(rec.index, static_cast<std::int64_t>(i));
    // The dead time's whole step (0.1 s at 15 Hz: m = 1) shifts the inputs by one stage.
    const int m = static_cast<int>(std::floor(o.input_delay_s / o.period_s + 1e-9));
    EXPECT_EQ(rec.qp.horizon, o.horizon + m);
    ReplayQp(rec, &solver, &s);
    const QpAgreement a = CompareQp(rec, s);
    EXPECT_TRUE(a.status_equal) << "QP " << i;
    EXPECT_LE(a.objective_rel, 1e-9) << "QP " << i;
    EXPECT_LE(a.primal_abs, 1e-6) << "QP " << i;
    EXPECT_EQ(s.iterations, rec.iterations) << "QP " << i;
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace softmpc
