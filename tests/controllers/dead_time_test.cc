// The dead time out of the QP's state (SqpOptions::dead_time = "shift"): the inputs already
// applied enter the prediction over the dead time as constants, each planned input sits in the
// stage it first acts on, and the state no longer grows with the rate. The closed loop must be
// the one of the delay-line form (every stage carrying the inputs still in the dead time), which
// reads the same Ocp another way.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <vector>

#include "../common/arm_fixtures.h"
#include "../common/mpc_fixtures.h"
#include "closed_loop.h"
#include "controllers/mpc_controller.h"
#include "optimal_control/sqp_solver.h"

namespace softmpc {
namespace {

using testing::LoopOptions;
using testing::ShippedArm;
using testing::ShippedMpcOptions;

struct Commands {
  std::vector<Eigen::VectorXd> u;
  testing::LoopResult loop;
  long qp_iterations = 0;  // the steps' interior-point iterations, summed
};

// A closed loop on the harness plant with the arm file's valves (the dead time the MPC models),
// recording every command.
Commands RunRecorded(const ArmModel& model, MpcOptions o, const std::string& dead_time,
             std::function<Eigen::Vector3d(double)> reference, double duration_s) {
  o.solver_type = o.sqp.type = "rti";
  o.sqp.dead_time = dead_time;
  o.sqp.qp.tolerance = 1e-12;  // the QPs to what the problem's conditioning allows
  LoopOptions lo;
  lo.reference = std::move(reference);
  lo.duration_s = duration_s;
  lo.plant.tau_s = model.params().valves.front().tau_s;
  lo.plant.dead_time_s = model.params().valves.front().dead_time_s;
  lo.du_max_pa = o.constraints.du_max_pa;
  Commands c;
  lo.check = [&](int, const Controller& ctl, const Observation&, const Command& cmd) {
    c.u.push_back(cmd.pseudo_pressures);
    c.qp_iterations += ctl.stats().iterations;
  };
  MpcController mpc(model, o);
  c.loop = testing::RunLoop(mpc, model, lo);
  EXPECT_EQ(c.loop.inadmissible_commands, 0);
  EXPECT_EQ(c.loop.fallbacks, 0);
  return c;
}

double MaxDifferencePa(const Commands& a, const Commands& b) {
  EXPECT_EQ(a.u.size(), b.u.size());
  double d = 0;
  for (std::size_t i = 0; i < std::min(a.u.size(), b.u.size()); ++i)
    d = std::max(d, (a.u[i] - b.u[i]).cwiseAbs().maxCoeff());
  return d;
}

// The commands agree to what the QP can resolve: the input directions are weighted by
// R = 1e-12/Pa², so one form's own commands move by 8e-6 Pa when its QP tolerance goes from 1e-12
// to 1e-11 (and by 18 Pa from 1e-12 to the shipped 1e-9). 2e-5 Pa is 1e-9 of the commands.
constexpr double kSameCommandsPa = 2e-5;

int DelaySteps(const MpcOptions& o) {
  return static_cast<int>(std::floor(o.input_delay_s / o.period_s + 1e-9));
}

TEST(DeadTime, ShiftGivesTheDelayLinesCommandsOnTheCircle) {
  const ArmModel model = ShippedArm("sopra.yaml");
  const MpcOptions o = ShippedMpcOptions("robust_mpc", model);
  ASSERT_EQ(o.sqp.dead_time, "shift");  // the shipped choice
  ASSERT_GE(DelaySteps(o), 1);          // 0.1 s at 15 Hz: one whole step and a fractional rest
  const Commands shift = RunRecorded(model, o, "shift", testing::Circle(10.0), 6.0);
  const Commands line = RunRecorded(model, o, "delay_line", testing::Circle(10.0), 6.0);
  EXPECT_LE(MaxDifferencePa(shift, line), kSameCommandsPa);
  // Not a loop that ignores the planned inputs: the command moves by kPa over the run.
  double range = 0;
  for (const auto& u : shift.u) range = std::max(range, (u - shift.u.front()).cwiseAbs().maxCoeff());
  EXPECT_GT(range, 1e3);
}

// robust_mpc's step QPs from the previous QP's step of x_0 (SqpOptions::qp_guess_initial_state,
// on by its defaults; issue 29's fifth round) at 100 Hz with its 0.5 s preview: the same
// commands as from the zero step (the QP is the same, only its interior point starts
// elsewhere), in fewer interior-point iterations (a guess that is not used, or one that points
// the wrong way, does not take fewer).
TEST(DeadTime, TheInitialStateGuessGivesTheSameCommandsInFewerIterations) {
  const ArmModel model = ShippedArm("sopra.yaml");
  MpcOptions o = ShippedMpcOptions("robust_mpc", model);
  ASSERT_TRUE(o.sqp.qp_guess_initial_state);
  o.period_s = 0.01;
  o.horizon = 50;
  const Commands guess = RunRecorded(model, o, "shift", testing::Circle(10.0), 2.0);
  o.sqp.qp_guess_initial_state = false;
  const Commands zero = RunRecorded(model, o, "shift", testing::Circle(10.0), 2.0);
  EXPECT_LE(MaxDifferencePa(guess, zero), kSameCommandsPa);
  std::cout << "100 Hz, 2 s: " << guess.qp_iterations << " QP iterations from the x_0 guess, "
            << zero.qp_iterations << " from the zero step\n";
  EXPECT_LT(guess.qp_iterations, zero.qp_iterations);
}

TEST(DeadTime, ShiftGivesTheDelayLinesCommandsOnTheSquaresActiveLimits) {
  const ArmModel model = ShippedArm("sopra.yaml");
  const MpcOptions o = ShippedMpcOptions("robust_mpc", model);
  // To past the first corner: the hexagon and rate rows active.
  const Commands shift = RunRecorded(model, o, "shift", testing::Square(), 7.0);
  const Commands line = RunRecorded(model, o, "delay_line", testing::Square(), 7.0);
  EXPECT_LE(MaxDifferencePa(shift, line), kSameCommandsPa);
}

// With pressure states the valves' lag is in the model and only their dead time is an input
// delay (under one period at 15 Hz): at 50 Hz it is whole steps.
TEST(DeadTime, ShiftGivesTheDelayLinesCommandsWithPressureStates) {
  const ArmModel model = ShippedArm("sopra.yaml");
  MpcOptions o = ShippedMpcOptions("pressure_mpc", model);
  ASSERT_TRUE(o.pressure_states);
  o.period_s = 0.02;
  o.horizon = 25;
  ASSERT_GE(DelaySteps(o), 2);
  const Commands shift = RunRecorded(model, o, "shift", testing::Circle(10.0), 4.0);
  const Commands line = RunRecorded(model, o, "delay_line", testing::Circle(10.0), 4.0);
  EXPECT_LE(MaxDifferencePa(shift, line), kSameCommandsPa);
}

// The comparison has teeth: a prediction over the dead time one step off (the controller told the
// dead time is one period longer) moves the commands by far more than the tolerance.
TEST(DeadTime, APredictionOneStepOffIsCaught) {
  const ArmModel model = ShippedArm("sopra.yaml");
  MpcOptions o = ShippedMpcOptions("robust_mpc", model);
  const Commands right = RunRecorded(model, o, "shift", testing::Circle(10.0), 4.0);
  o.input_delay_s += o.period_s;
  const Commands off = RunRecorded(model, o, "shift", testing::Circle(10.0), 4.0);
  EXPECT_GT(MaxDifferencePa(right, off), 1.0);
}

// At 100 Hz the dead time is 10 steps: the delay-line form carries 10 inputs in every stage's
// state, the shift one (two with the fractional rest), whatever the rate; both solve the same Ocp.
TEST(DeadTime, TheStateSizeDoesNotGrowWithTheRate) {
  const ArmModel model = ShippedArm("sopra.yaml");
  MpcOptions o = ShippedMpcOptions("robust_mpc", model);
  o.period_s = 0.01;
  o.horizon = 20;
  o.solver_type = o.sqp.type = "rti";
  o.disturbance.enabled = false;
  const int m = DelaySteps(o);
  ASSERT_GE(m, 9);
  MpcController c(model, o);
  Observation obs;
  obs.q = Eigen::Vector4d(0.3, -0.2, 0.5, 0.4);
  obs.dq = Eigen::VectorXd::Constant(model.nq(), 0.05);
  obs.chamber_pressures = Eigen::VectorXd::Constant(model.num_chambers(), 20000.0);
  c.Reset(obs);
  ReferencePreview ref;
  for (int k = 0; k <= o.horizon; ++k) ref.points.emplace_back(0.05, 0.002 * k, -0.26);
  c.Compute(obs, ref);
  ASSERT_FALSE(c.stats().fallback);
  Ocp& ocp = const_cast<Ocp&>(c.ocp());
  const int nx = ocp.dims().nx, nu = ocp.dims().nu;
  SqpOptions so;
  so.type = "sqp";
  so.qp.tolerance = 1e-10;
  Eigen::VectorXd z[2];
  int i = 0;
  for (const std::string form : {"shift", "delay_line"}) {
    so.dead_time = form;
    SqpSolver solver(so);
    OcpSolution sol = c.solution();
    ASSERT_EQ(solver.Solve(ocp, &sol), SolveStatus::kSolved) << form;
    z[i++] = sol.z;
    const StageQp& qp = solver.qp();
    int widest = 0;
    for (int n : qp.nx) widest = std::max(widest, n);
    if (form == "shift") {
      EXPECT_EQ(solver.dead_time_shift(), m);
      EXPECT_LE(widest, nx + 2 * nu);
      EXPECT_EQ(qp.horizon, o.horizon + m);
    } else {
      EXPECT_EQ(solver.dead_time_shift(), 0);
      EXPECT_GE(widest, nx + m * nu);
      EXPECT_EQ(qp.horizon, o.horizon);
    }
  }
  EXPECT_LT(((z[0] - z[1]).array() / ocp.variable_scale.array()).abs().maxCoeff(), 1e-7);
}

}  // namespace
}  // namespace softmpc
