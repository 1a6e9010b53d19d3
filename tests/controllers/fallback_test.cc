// MpcController's fallback when the linear model it builds is not finite
// (`Fallback(SolveStatus::kNumericalFailure)` in Compute), driven for real: an observation with
// a huge but finite q̇ passes the observation check (sizes, finiteness, fresh time) but its
// Coriolis and centrifugal forces (∝ q̇²) overflow to infinity, so the affine term w of the
// linear model and w_d of its zero-order hold are not finite. (At q̇ = 1e100 they are still
// finite, ~1e196: the matrix exponential's scaling and squaring copes, and no fallback is due.) No solver fault is injected: the solver is the
// shipped Ipopt, and the only thing wrong is the model built from that observation.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "closed_loop.h"
#include "controllers/command_limiter.h"
#include "controllers/factory.h"
#include "controllers/mpc_controller.h"
#include "model/actuation.h"
#include "model/arm_data.h"
#include "model/dynamics.h"
#include "model/linear_model.h"

namespace softmpc {
namespace {

using testing::Circle;
using testing::LoopOptions;
using testing::LoopResult;
using testing::RunLoop;

ArmModel Sopra() { return ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml"); }
std::string ConfigFile(const std::string& type) {
  return std::string(SOFTMPC_SOURCE_DIR) + "/config/controllers/" + type + ".yaml";
}

constexpr double kHugeRate = 1e160;  // rad/s: finite; q̇² = 1e320 overflows a double

// The premise, checked on the model itself: at q̇ = kHugeRate the observation is finite but the
// discretised linear model is not (so what the controller sees is the model branch, not the
// observation check).
TEST(FallbackTest, HugeFiniteRateMakesTheDiscretisedModelNonFinite) {
  const ArmModel model = Sopra();
  ArmData data = model.MakeData();
  const Eigen::VectorXd q = Eigen::VectorXd::Constant(model.nq(), 0.1);
  const Eigen::VectorXd dq = Eigen::VectorXd::Constant(model.nq(), kHugeRate);
  ASSERT_TRUE(dq.allFinite());
  UpdateModel(model, data, q, dq);
  LinearModelWorkspace ws(model, LinearModelOptions());
  LinearModel lm;
  Discretize(model, data, 1.0 / 15.0, ws, &lm);
  EXPECT_FALSE(lm.Ad.allFinite() && lm.Bd.allFinite() && lm.wd.allFinite());
  // ... and at a normal rate it is finite: the overflow is what the huge rate does.
  UpdateModel(model, data, q, Eigen::VectorXd::Constant(model.nq(), 0.5));
  Discretize(model, data, 1.0 / 15.0, ws, &lm);
  EXPECT_TRUE(lm.Ad.allFinite() && lm.Bd.allFinite() && lm.wd.allFinite());
}

// In closed loop, three observations with q̇ = 1e100 (two in a row, one alone) each give a
// kNumericalFailure fallback, counted in the stats; the command is finite, inside [0, p_max] and
// the hexagons, within the rate limit, and is what the `fallback` option says: `hold` repeats the
// previous command, `plan` sends the next input of the last accepted plan (input 1, then 2 for
// the second failure in a row) through the limiter. The loop recovers with no other fallback.
TEST(FallbackTest, NonFiniteLinearModelFallsBackPerPolicyWithSafeCommandsAndCounts) {
  const ArmModel model = Sopra();
  for (const std::string policy : {"plan", "hold"}) {
    SCOPED_TRACE(policy);
    MpcOptions o = LoadMpcOptions("robust_mpc", model, YAML::LoadFile(ConfigFile("robust_mpc")),
                                  ConfigFile("robust_mpc"));
    o.fallback = policy;
    o.input_delay_s = 0;  // the test plant's valves are ideal: the controller is told so
    MpcController c(model, o);
    const std::set<int> bad = {20, 21, 30};
    LoopOptions lo;
    lo.reference = Circle(10.0);
    lo.duration_s = 3;
    lo.du_max_pa = o.constraints.du_max_pa;
    lo.corrupt = [&](int k, Observation* obs) {
      if (bad.count(k)) obs->dq.setConstant(kHugeRate);
    };
    const CommandLimiter limiter(model, o.constraints.du_max_pa, 0.0);
    const OcpDims& dims = c.ocp().dims();
    Eigen::MatrixXd plan(dims.nu, dims.horizon);
    int since_plan = -1, numerical = 0, other_fallbacks = 0, mismatches = 0, unsafe = 0;
    long last_count = 0;
    int count_errors = 0;
    Eigen::VectorXd previous;
    lo.check = [&](int k, const Controller& ctl, const Observation&, const Command& cmd) {
      const ControllerStats& s = ctl.stats();
      if (s.fallback_count != last_count + (s.fallback ? 1 : 0)) ++count_errors;
      last_count = s.fallback_count;
      if (bad.count(k)) {
        if (s.fallback && s.status == SolveStatus::kNumericalFailure) ++numerical;
      } else if (s.fallback) {
        ++other_fallbacks;
      }
      // Safe whatever happened.
      const Eigen::VectorXd& u = cmd.pseudo_pressures;
      const Eigen::VectorXd& p = cmd.chamber_pressures;
      if (!u.allFinite() || !p.allFinite() || p.minCoeff() < -1e-9 ||
          p.maxCoeff() > model.p_max() + 1e-9 || HexagonLoad(model, u) > 1 + 1e-9 ||
          (previous.size() && (u - previous).cwiseAbs().maxCoeff() >
                                  o.constraints.du_max_pa * (1 + 1e-9)))
        ++unsafe;
      if (!s.fallback) {
        for (int j = 0; j < dims.horizon; ++j)
          plan.col(j) = c.solution().z.segment(dims.u_offset(j), dims.nu);
        since_plan = 0;
      } else if (bad.count(k)) {
        ++since_plan;
        Eigen::VectorXd expected = previous;
        if (policy == "plan") {
          expected = plan.col(since_plan);
          limiter.Apply(previous, expected);
          // The plan's inputs differ: the check can tell input 1 from 0 and 2.
          if (plan.col(since_plan).isApprox(plan.col(since_plan - 1), 1e-9)) ++mismatches;
        }
        if (!u.isApprox(expected, 1e-12)) ++mismatches;
        // Not the held command under `plan` (the policies are distinguishable here).
        if (policy == "plan" && u.isApprox(previous, 1e-12)) ++mismatches;
      }
      previous = u;
    };
    const LoopResult r = RunLoop(c, model, lo);
    EXPECT_EQ(numerical, 3);
    EXPECT_EQ(other_fallbacks, 0);
    EXPECT_EQ(r.fallbacks, 3);
    EXPECT_EQ(c.stats().fallback_count, 3);
    EXPECT_EQ(count_errors, 0);
    EXPECT_EQ(mismatches, 0);
    EXPECT_EQ(unsafe, 0);
    EXPECT_EQ(r.inadmissible_commands, 0);
    EXPECT_GT(r.steps, 40);
  }
}

}  // namespace
}  // namespace softmpc
