// The lab's feedback controllers as baselines (osc, inverse_dynamics, curvature_pid): their laws
// against the model they are built on, their closed loops on the model-matched plant, and the
// safe-command rules under bad input.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <cmath>
#include <random>

#include "closed_loop.h"
#include "tests/common/arm_fixtures.h"
#include "controllers/command_limiter.h"
#include "controllers/curvature_pid_controller.h"
#include "controllers/factory.h"
#include "controllers/inverse_dynamics_controller.h"
#include "controllers/osc_controller.h"
#include "controllers/task_space.h"
#include "model/actuation.h"
#include "model/dynamics.h"
#include "model/kinematics.h"
#include "model/statics.h"

namespace softmpc {
namespace {

using testing::LoopOptions;
using testing::LoopResult;
using testing::RunLoop;
using testing::ShippedArm;

// A bent state on the paper circle (the IK of its point at 60°) and its static pressures.
struct BentState {
  Eigen::VectorXd q, dq, p;
  Eigen::Vector3d tip;
};
BentState MakeBentState(const ArmModel& model, double dq_scale = 0.0) {
  ArmData data = model.MakeData();
  BentState s;
  s.q = Eigen::VectorXd::Zero(model.nq());
  const double a = M_PI / 3;
  SolveIk(model, data, Eigen::Vector3d(0.1 * std::cos(a), 0.1 * std::sin(a), -0.26), IkOptions(),
          s.q);
  Eigen::VectorXd u(model.nu());
  StaticPseudoPressure(model, data, s.q, u);
  s.p.setZero(model.num_chambers());
  PseudoToChamber(model, u, s.p);
  s.dq = dq_scale * Eigen::VectorXd::LinSpaced(model.nq(), 0.3, -0.5);
  Kinematics(model, data, s.q);
  s.tip = data.tip;
  return s;
}
Observation ObservationOf(const BentState& s) {
  Observation o;
  o.q = s.q;
  o.dq = s.dq;
  o.chamber_pressures = s.p;
  o.tip = s.tip;
  return o;
}
// Points of r(t) = c + (a t + b t²/2) at the controller's period: ṙ(0) = a, r̈ = b exactly.
ReferencePreview Parabola(const Eigen::Vector3d& c, const Eigen::Vector3d& a,
                          const Eigen::Vector3d& b, double period) {
  ReferencePreview p;
  for (int k = 0; k <= 2; ++k) {
    const double t = k * period;
    p.points.push_back(c + a * t + 0.5 * b * t * t);
  }
  return p;
}
// Tip acceleration J q̈ + J̇ q̇ the model gives the applied command (no valves, no disturbance).
Eigen::Vector3d TipAcceleration(const ArmModel& model, const BentState& s, const Eigen::VectorXd& u) {
  ArmData data = model.MakeData();
  UpdateModel(model, data, s.q, s.dq);
  Eigen::VectorXd ddq(model.nq());
  ForwardDynamics(model, data, s.q, s.dq, u, Eigen::VectorXd(), ddq);
  Kinematics(model, data, s.q);
  Eigen::VectorXd scratch;
  const Eigen::Matrix3Xd J = data.tip_jacobian;
  return J * ddq + TipVelocityProductAcceleration(model, data, s.q, s.dq, scratch);
}

TEST(DampedPseudoInverseTest, IsMoorePenroseAboveTheThresholdAndBoundedBelow) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 0.2);
  Eigen::MatrixXd J(3, 4);
  for (int i = 0; i < J.size(); ++i) J(i) = n(rng);
  const Eigen::VectorXd s = J.jacobiSvd().singularValues();
  ASSERT_GT(s.minCoeff(), 0.02);
  Eigen::MatrixXd pinv;
  DampedPseudoInverse(J, 0.5 * s.minCoeff(), 0.1, pinv);
  const Eigen::MatrixXd mp = J.completeOrthogonalDecomposition().pseudoInverse();
  EXPECT_LT((pinv - mp).norm(), 1e-12 * mp.norm());
  // A singular direction: σ₃ → 0. The damped inverse stays bounded, Moore–Penrose grows as 1/σ.
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeThinU | Eigen::ComputeThinV);
  Eigen::Vector3d sv = svd.singularValues();
  for (double s3 : {1e-3, 1e-6}) {
    sv(2) = s3;
    const Eigen::MatrixXd Js = svd.matrixU() * sv.asDiagonal() * svd.matrixV().transpose();
    DampedPseudoInverse(Js, 0.1, 0.05, pinv);
    EXPECT_LT(pinv.norm(), 1.0 / (0.05 * 0.05) * s3 + 1.0 / sv(1) * 2) << s3;
    EXPECT_GT(Js.completeOrthogonalDecomposition().pseudoInverse().norm(), 0.9 / s3);
  }
  // Continuous at the threshold: just below it equals just above it to first order.
  sv(2) = 0.1 * (1 + 1e-9);
  Eigen::MatrixXd above, below;
  DampedPseudoInverse(svd.matrixU() * sv.asDiagonal() * svd.matrixV().transpose(), 0.1, 0.05, above);
  sv(2) = 0.1 * (1 - 1e-9);
  DampedPseudoInverse(svd.matrixU() * sv.asDiagonal() * svd.matrixV().transpose(), 0.1, 0.05, below);
  EXPECT_LT((above - below).norm(), 1e-6 * above.norm());
}

TEST(TaskSpaceTest, VelocityProductAccelerationIsTheTipsSecondDerivativeAtZeroAcceleration) {
  const ArmModel model = ShippedArm("sopra.yaml");
  const BentState s = MakeBentState(model, 1.0);
  ArmData data = model.MakeData();
  Eigen::VectorXd scratch;
  const Eigen::Vector3d a = TipVelocityProductAcceleration(model, data, s.q, s.dq, scratch);
  // d²/dt² E(q + t q̇) at t = 0 by a second difference of tip positions (independent of J).
  const double h = 1e-3;
  auto tip = [&](double t) {
    Kinematics(model, data, s.q + t * s.dq);
    return Eigen::Vector3d(data.tip);
  };
  const Eigen::Vector3d fd = (tip(h) - 2 * tip(0) + tip(-h)) / (h * h);
  EXPECT_GT(a.norm(), 1e-3);
  EXPECT_LT((a - fd).norm(), 1e-5 * a.norm() + 1e-8);
}

TEST(ReferenceDerivativesTest, ExactOnAParabola) {
  const Eigen::Vector3d c(0.1, 0, -0.26), a(0.02, -0.01, 0.005), b(0.3, 0.1, -0.2);
  Eigen::Vector3d r, dr, ddr;
  ASSERT_TRUE(ReferenceDerivatives(Parabola(c, a, b, 0.02), 0.02, &r, &dr, &ddr));
  EXPECT_LT((r - c).norm(), 1e-15);
  EXPECT_LT((dr - a).norm(), 1e-12);
  EXPECT_LT((ddr - b).norm(), 1e-9);
  ReferencePreview empty;
  EXPECT_FALSE(ReferenceDerivatives(empty, 0.02, &r, &dr, &ddr));
}

TEST(OscTest, TheTipAcceleratesAsThePdLawSaysAtRest) {
  const ArmModel model = ShippedArm("sopra.yaml");
  const BentState s = MakeBentState(model);
  OscOptions o;
  OscController osc(model, o);
  // Λ is undamped here: the smallest eigenvalue of J B⁻¹ Jᵀ is above the threshold.
  {
    ArmData data = model.MakeData();
    UpdateModel(model, data, s.q, s.dq);
    const Eigen::Matrix3d M = data.tip_jacobian * data.B.llt().solve(data.tip_jacobian.transpose());
    ASSERT_GT(M.selfadjointView<Eigen::Lower>().eigenvalues().minCoeff(), o.inertia_threshold_per_kg);
  }
  osc.Reset(ObservationOf(s));
  // 1 mm off, the reference moving and accelerating: ẍ_d = r̈ + k_p e + k_d ṙ.
  const Eigen::Vector3d e(0.0006, -0.0005, 0.0004), v(0.004, 0.003, 0), b(0.02, -0.01, 0.01);
  const Command& cmd = osc.Compute(ObservationOf(s), Parabola(s.tip + e, v, b, osc.period()));
  ASSERT_FALSE(osc.stats().saturated);
  const Eigen::Vector3d expected = b + o.kp_per_s2 * e + o.kd_per_s * v;
  EXPECT_LT((osc.desired_acceleration() - expected).norm(), 1e-9 * expected.norm() + 1e-9);
  const Eigen::Vector3d measured = TipAcceleration(model, s, cmd.pseudo_pressures);
  EXPECT_LT((measured - expected).norm(), 1e-6) << measured.transpose() << " / " << expected.transpose();
}

// τ's null-space part: its change with k_null at a moving state.
Eigen::VectorXd NullTorque(const ArmModel& model, const BentState& s, const std::string& projector) {
  OscOptions o;
  o.null_space = projector;
  o.pinv_threshold = 0.01;  // below the state's smallest singular value: J̄ is Moore–Penrose
  o.k_null_nms = 0;
  OscController a(model, o);
  o.k_null_nms = 1e-2;
  OscController b(model, o);
  const ReferencePreview r = Parabola(s.tip, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), o.command.period_s);
  a.Reset(ObservationOf(s));
  b.Reset(ObservationOf(s));
  a.Compute(ObservationOf(s), r);
  b.Compute(ObservationOf(s), r);
  return b.law_force() - a.law_force();
}

TEST(OscTest, TheDynamicNullSpaceTorqueDoesNotAccelerateTheTip) {
  const ArmModel model = ShippedArm("sopra.yaml");
  const BentState s = MakeBentState(model, 1.0);
  ArmData data = model.MakeData();
  UpdateModel(model, data, s.q, s.dq);
  const Eigen::MatrixXd J = data.tip_jacobian;
  const Eigen::LLT<Eigen::MatrixXd> llt(data.B);
  const Eigen::VectorXd dyn = NullTorque(model, s, "dynamic");
  ASSERT_GT(dyn.norm(), 1e-4);
  const Eigen::VectorXd ddq_dyn = llt.solve(dyn);  // its effect: the generalised acceleration
  EXPECT_LT((J * ddq_dyn).norm(), 1e-9 * (J * J.transpose()).norm() * ddq_dyn.norm());
  // The lab's kinematic projector removes the torque's task-force part, J̄ᵀ Δτ = 0, but (not
  // being dynamically consistent) it does move the tip.
  const Eigen::VectorXd kin = NullTorque(model, s, "kinematic");
  Eigen::MatrixXd jbar;
  DampedPseudoInverse(J, 0.01, 0.1, jbar);
  ASSERT_GT(J.jacobiSvd().singularValues().minCoeff(), 0.01);
  EXPECT_LT((jbar.transpose() * kin).norm(), 1e-9 * kin.norm());
  EXPECT_GT((J * llt.solve(kin)).norm(), 1e-3 * J.norm() * llt.solve(kin).norm());
}

TEST(InverseDynamicsTest, WithAnExactModelTheArmAcceleratesAsCommanded) {
  const ArmModel model = ShippedArm("sopra.yaml");
  const BentState s = MakeBentState(model, 0.5);
  InverseDynamicsController id(model, InverseDynamicsOptions());
  id.Reset(ObservationOf(s));
  const Command& cmd = id.Compute(ObservationOf(s),
                                  Parabola(s.tip + Eigen::Vector3d(0.0005, 0, -0.0003),
                                           Eigen::Vector3d(0.01, 0, 0), Eigen::Vector3d::Zero(),
                                           id.period()));
  ASSERT_FALSE(id.stats().saturated);
  ArmData data = model.MakeData();
  UpdateModel(model, data, s.q, s.dq);
  Eigen::VectorXd ddq(model.nq());
  ForwardDynamics(model, data, s.q, s.dq, cmd.pseudo_pressures, Eigen::VectorXd(), ddq);
  EXPECT_GT(id.ddq_ref().norm(), 1e-2);
  EXPECT_LT((ddq - id.ddq_ref()).norm(), 1e-8 * id.ddq_ref().norm());
  // With J̄ Moore–Penrose (threshold below the state's smallest singular value) it is a right
  // inverse: the tip then accelerates as ẍ_d. (The lab's threshold, 0.1 m/rad, damps the tip
  // Jacobian's weakest direction in every configuration of the circle: σ_min ≈ 0.02 m/rad.)
  InverseDynamicsOptions mp;
  mp.pinv_threshold = 0.01;
  InverseDynamicsController exact(model, mp);
  exact.Reset(ObservationOf(s));
  const Eigen::VectorXd u = exact.Compute(ObservationOf(s), Parabola(s.tip + Eigen::Vector3d(0.0005, 0, -0.0003),
                                          Eigen::Vector3d(0.01, 0, 0), Eigen::Vector3d::Zero(),
                                          exact.period())).pseudo_pressures;
  ASSERT_FALSE(exact.stats().saturated);
  EXPECT_LT((TipAcceleration(model, s, u) - exact.desired_acceleration()).norm(),
            1e-6 * exact.desired_acceleration().norm());
}

// Holds a static target for `duration` s; LoopResult over the last second.
LoopResult HoldTarget(Controller& c, const ArmModel& model, const Eigen::Vector3d& target,
                      double duration, const ArmModel* plant_arm = nullptr,
                      const Eigen::Vector3d& tip_force = Eigen::Vector3d::Zero(),
                      std::function<void(int, const Controller&, const Observation&, const Command&)>
                          check = nullptr) {
  LoopOptions o;
  o.reference = [target](double) { return target; };
  o.duration_s = duration;
  o.metrics_from_s = duration - 1;
  o.start_on_reference = false;  // straight, at rest: the target is a step away
  o.plant_arm = plant_arm;
  o.tip_force = tip_force;
  o.check = std::move(check);
  return RunLoop(c, model, o);
}

TEST(OscTest, ConvergesToAStaticTargetAndStaysNearItUnderModelError) {
  const ArmModel model = ShippedArm("sopra.yaml");
  const Eigen::Vector3d target(0.06, 0.04, -0.27);
  OscController osc(model, OscOptions());
  const LoopResult matched = HoldTarget(osc, model, target, 6);
  EXPECT_EQ(matched.inadmissible_commands, 0);
  EXPECT_LT(matched.final_error_m, 2e-4);
  // A plant 20 % stiffer than the model: no integral action, so a bias remains, the one the
  // law's equilibrium predicts: at rest A u = K_plant q + g with u = A⁺(Jᵀ Λ k_p e + g + K q), so
  // Jᵀ Λ k_p e = ΔK q. The PD spring Jᵀ Λ k_p is soft on this light arm: centimetres.
  ArmParams stiff = model.params();
  for (auto& seg : stiff.segments) seg.stiffness_nm_per_rad *= 1.2;
  const ArmModel plant = ArmModel::FromParams(stiff);
  OscController osc2(model, OscOptions());
  Eigen::VectorXd q_end;
  const LoopResult mismatched =
      HoldTarget(osc2, model, target, 8, &plant, Eigen::Vector3d::Zero(),
                 [&](int, const Controller&, const Observation& o, const Command&) { q_end = o.q; });
  EXPECT_EQ(mismatched.inadmissible_commands, 0);
  ArmData data = model.MakeData();
  UpdateModel(model, data, q_end, Eigen::VectorXd::Zero(model.nq()));
  const Eigen::MatrixXd J = data.tip_jacobian;
  const Eigen::Matrix3d lambda = (J * data.B.llt().solve(J.transpose())).inverse();
  const Eigen::MatrixXd spring = J.transpose() * lambda * OscOptions().kp_per_s2;  // nq × 3
  const Eigen::Vector3d e_pred =
      spring.colPivHouseholderQr().solve((plant.K() - model.K()) * q_end);
  std::printf("osc static target: matched %.3g m; 20%% stiffer plant %.4g m, equilibrium %.4g m\n",
              matched.final_error_m, mismatched.final_error_m, e_pred.norm());
  EXPECT_GT(mismatched.final_error_m, 1e-3);
  EXPECT_NEAR(mismatched.final_error_m, e_pred.norm(), 0.05 * e_pred.norm());
}

CurvaturePidOptions PidWithIntegral() {
  CurvaturePidOptions o;
  o.ki_pa_per_rad_s = (Eigen::VectorXd(2) << 1.7e5, 1.4e5).finished();  // Ziegler–Nichols' I
  return o;
}

TEST(CurvaturePidTest, IntegralActionRemovesAConstantDisturbance) {
  const ArmModel model = ShippedArm("sopra.yaml");
  const Eigen::Vector3d target(0.06, 0.04, -0.27), push(0.15, 0, 0);  // 0.15 N on the tip
  CurvaturePidController p(model, CurvaturePidOptions());
  CurvaturePidController pi(model, PidWithIntegral());
  const LoopResult rp = HoldTarget(p, model, target, 8, nullptr, push);
  const LoopResult rpi = HoldTarget(pi, model, target, 8, nullptr, push);
  EXPECT_EQ(rpi.inadmissible_commands, 0);
  EXPECT_GT(rp.final_error_m, 3e-3);   // P only: a steady offset
  EXPECT_LT(rpi.final_error_m, 5e-4);  // PI: gone
}

TEST(CurvaturePidTest, AntiWindupKeepsTheIntegralBoundedAtAPressureLimit) {
  const ArmModel model = ShippedArm("sopra.yaml");
  // Beyond reach with 65 kPa: the IK's best configuration needs more than the chambers give.
  const Eigen::Vector3d target(0.25, 0.0, -0.12);
  CurvaturePidController pi(model, PidWithIntegral());
  double early = 0, late = 0;
  int saturated = 0;
  const LoopResult r = HoldTarget(pi, model, target, 10, nullptr, Eigen::Vector3d::Zero(),
                                  [&](int step, const Controller& c, const Observation&, const Command&) {
                                    const double z = pi.integral().lpNorm<Eigen::Infinity>();
                                    (step * c.period() < 5 ? early : late) =
                                        std::max(step * c.period() < 5 ? early : late, z);
                                    saturated += c.stats().saturated;
                                  });
  EXPECT_EQ(r.inadmissible_commands, 0);
  EXPECT_GT(saturated, r.steps / 2);  // the limit holds the command most of the run
  EXPECT_GT(early, 1e3);              // the integral did act
  EXPECT_LE(late, early * 1.05 + 1.0);  // and stopped growing at the limit
  EXPECT_LT(late, 0.5 * PidWithIntegral().integral_limit_pa);  // not by the clamp
}

// Every command admissible, whatever the observation and the preview.
TEST(LabControllersTest, EveryCommandIsSafeUnderBadInput) {
  const ArmModel model = ShippedArm("sopra.yaml");
  const BentState s = MakeBentState(model, 1.0);
  for (const std::string type : {"osc", "inverse_dynamics", "curvature_pid"}) {
    SCOPED_TRACE(type);
    std::unique_ptr<Controller> c = MakeController(type, model, YAML::Node(), "<test>");
    const double du = YAML::LoadFile(std::string(SOFTMPC_SOURCE_DIR) + "/config/controllers/" + type +
                                     ".yaml")["du_max_pa_per_s"].as<double>() * c->period();
    const CommandLimiter limiter(model, du, 0.0);
    c->Reset(ObservationOf(s));
    Eigen::VectorXd u_prev = c->Compute(ObservationOf(s), Parabola(s.tip, {}, {}, c->period())).pseudo_pressures;
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> pick(0, 1);
    long fallbacks = 0;
    for (int k = 0; k < 400; ++k) {
      Observation o = ObservationOf(s);
      ReferencePreview r = Parabola(s.tip + Eigen::Vector3d(0.05 * pick(rng), 0, 0), {}, {}, c->period());
      switch (k % 8) {
        case 0: o.q(1) = NAN; break;
        case 1: o.dq(0) = INFINITY; break;
        case 2: o.tip(2) = NAN; break;                          // no measured tip: FK
        case 3: r.points.clear(); break;
        case 4: r.points[0].x() = NAN; break;
        case 5: o.q *= 1e3; o.dq *= 1e6; break;                 // absurd but finite
        case 6: r.points[1] = Eigen::Vector3d(1e6, -1e6, 1e6); break;  // absurd preview
        case 7: o.q.resize(1); break;
      }
      const Command& cmd = c->Compute(o, r);
      ASSERT_TRUE(cmd.pseudo_pressures.allFinite() && cmd.chamber_pressures.allFinite());
      ASSERT_TRUE(limiter.Admissible(u_prev, cmd.pseudo_pressures)) << "step " << k;
      ASSERT_TRUE((cmd.chamber_pressures.array() >= -1e-9).all() &&
                  (cmd.chamber_pressures.array() <= model.p_max() * (1 + 1e-9)).all());
      fallbacks += c->stats().fallback;
      u_prev = cmd.pseudo_pressures;
    }
    EXPECT_GE(fallbacks, 400 / 8 * 4);  // NaN q, inf q̇, no preview, NaN reference, bad size
  }
}

}  // namespace
}  // namespace softmpc
