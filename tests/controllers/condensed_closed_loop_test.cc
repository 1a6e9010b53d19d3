// solver.qp: the closed loop with the condensed active-set QP gives the commands of the Riccati
// interior point (robust_mpc on the circle and the square, soft_mpc's soft joint-set rows on
// the circle, rti with its preparation).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "closed_loop.h"
#include "controllers/mpc_controller.h"
#include "controllers/mpc_options.h"
#include "model/arm_model.h"

namespace softmpc {
namespace {

const ArmModel& Sopra() {
  static const ArmModel model = ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml");
  return model;
}

struct Run {
  std::vector<Eigen::VectorXd> commands;
  testing::LoopResult result;
};

Run RunWith(MpcOptions o, const std::string& qp, bool square, double duration_s,
            double qp_tolerance = 0) {
  o.solver_type = "rti";
  o.sqp.qp_backend = qp;
  if (qp_tolerance > 0) o.sqp.qp.tolerance = qp_tolerance;
  testing::LoopOptions lo;
  lo.reference = square ? testing::Square() : testing::Circle(10.0);
  lo.duration_s = duration_s;
  Run run;
  lo.check = [&](int, const Controller&, const Observation&, const Command& c) {
    run.commands.push_back(c.pseudo_pressures);
  };
  MpcController c(Sopra(), o);
  run.result = testing::RunLoop(c, Sopra(), lo);
  return run;
}

double MaxDifference(const Run& a, const Run& b, double* mean) {
  double worst = 0, sum = 0;
  for (std::size_t i = 0; i < a.commands.size(); ++i) {
    const double d = (a.commands[i] - b.commands[i]).lpNorm<Eigen::Infinity>();
    worst = std::max(worst, d);
    sum += d;
  }
  *mean = a.commands.empty() ? 0.0 : sum / a.commands.size();
  return worst;
}

// Both back-ends solve every QP to its exact solution up to rounding, except where the interior
// point's polish is rejected: then its iterate is up to ~1e-2 off in the scaled inputs at an
// objective ~1e-6 above the optimum (the first, cold QP of soft_mpc and robust_mpc's circle,
// tests/optimal_control/condensed_qp_test.cc), and that difference lives on in the loop (tens of
// Pa for seconds). The reference is therefore the Riccati solver at qp_tolerance 1e-12, whose
// polish is accepted on these QPs: the condensed loop must give its commands to 1e-3 Pa on every
// entry (of ±50 kPa; measured: ≤ 5e-6 Pa on the circles, 1.6e-4 Pa on the square, whose active
// pressure limits make the QPs less well conditioned) over 75 steps, and the same tracking
// error to 1 nm. The default-tolerance Riccati loop's distance is printed.
void ExpectSameCommands(const MpcOptions& o, bool square, double duration_s, const char* what) {
  const Run riccati = RunWith(o, "riccati", square, duration_s, 1e-12);
  const Run condensed = RunWith(o, "condensed", square, duration_s);
  const Run loose = RunWith(o, "riccati", square, duration_s);
  ASSERT_EQ(riccati.commands.size(), condensed.commands.size()) << what;
  ASSERT_GT(riccati.commands.size(), 20u) << what;
  double mean = 0, mean_loose = 0;
  const double worst = MaxDifference(riccati, condensed, &mean);
  const double worst_loose = MaxDifference(loose, condensed, &mean_loose);
  std::printf(
      "%s: %zu steps, condensed vs riccati (tol 1e-12): max %.3g Pa, mean %.3g Pa; vs "
      "riccati (tol 1e-9): max %.3g Pa, mean %.3g Pa\n",
      what, riccati.commands.size(), worst, mean, worst_loose, mean_loose);
  EXPECT_LT(worst, 1e-3) << what;
  EXPECT_EQ(condensed.result.fallbacks, 0) << what;
  EXPECT_NEAR(riccati.result.rmse_m, condensed.result.rmse_m, 1e-9) << what;
}

TEST(CondensedClosedLoop, SameCommandsAsRiccati) {
  ExpectSameCommands(DefaultMpcOptions("robust_mpc", Sopra()), false, 5.0, "robust_mpc circle");
  ExpectSameCommands(DefaultMpcOptions("robust_mpc", Sopra()), true, 5.0, "robust_mpc square");
  MpcOptions soft = DefaultMpcOptions("soft_mpc", Sopra());
  ExpectSameCommands(soft, false, 5.0, "soft_mpc circle");
}

}  // namespace
}  // namespace softmpc
