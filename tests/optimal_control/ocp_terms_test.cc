// One generic derivative test over every OCP term (Crocoddyl NumDiff style): gradients against
// central finite differences of the value everywhere; exact Hessians against finite differences
// of the gradient; Gauss-Newton Hessians where they must be exact (outer gradient zero). Then
// the assembled OCP (gradient, Hessian structure with overlapping u_{k-1} blocks) and the
// Ipopt back-end against an independent KKT solve.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <functional>
#include <random>

#include "model/arm_data.h"
#include "model/arm_model.h"
#include "model/kinematics.h"
#include "optimal_control/ipopt_solver.h"
#include "optimal_control/mpc_constraints.h"
#include "optimal_control/ocp.h"
#include "optimal_control/ocp_terms.h"

namespace softmpc {
namespace {

ArmModel Sopra() { return ArmModel::FromYaml(SOFTMPC_SOURCE_DIR "/config/arms/sopra.yaml"); }

struct TermCase {
  std::string name;
  std::function<std::unique_ptr<OcpTerm>(const ArmModel&)> make;
  /// Sets the term's parameters so that its outer (task-space) gradient vanishes at the tip of
  /// q (Gauss-Newton terms only).
  std::function<void(OcpTerm*, const Eigen::Vector3d& tip)> make_stationary;
  /// Random parameters.
  std::function<void(OcpTerm*, std::mt19937&)> randomize;
};

std::vector<TermCase> AllTerms() {
  std::vector<TermCase> cases;
  cases.push_back({"tip_tracking",
                   [](const ArmModel& m) {
                     return std::make_unique<TipTrackingTerm>(m, Eigen::Vector3d(500, 300, 700),
                                                              Eigen::Vector3d(900, 800, 1000));
                   },
                   [](OcpTerm* t, const Eigen::Vector3d& tip) {
                     ReferencePreview p;
                     p.points.assign(1, tip);
                     static_cast<TipTrackingTerm*>(t)->SetReference(p);
                   },
                   [](OcpTerm* t, std::mt19937& rng) {
                     std::uniform_real_distribution<double> d(-0.1, 0.1);
                     ReferencePreview p;
                     for (int k = 0; k < 10; ++k) p.points.emplace_back(d(rng), d(rng), -0.26 + d(rng));
                     static_cast<TipTrackingTerm*>(t)->SetReference(p);
                   }});
  cases.push_back({"obstacle_penalty",
                   [](const ArmModel& m) { return std::make_unique<ObstacleTerm>(m, 2.0, 300.0, true); },
                   [](OcpTerm* t, const Eigen::Vector3d& tip) {
                     static_cast<ObstacleTerm*>(t)->centers() = {tip};
                   },
                   [](OcpTerm* t, std::mt19937& rng) {
                     std::uniform_real_distribution<double> d(-0.08, 0.08);
                     auto& c = static_cast<ObstacleTerm*>(t)->centers();
                     c.clear();
                     for (int i = 0; i < 3; ++i) c.emplace_back(d(rng), d(rng), -0.25 + d(rng));
                   }});
  cases.push_back({"joint_tracking",
                   [](const ArmModel& m) {
                     return std::make_unique<JointTrackingTerm>(
                         Eigen::VectorXd::LinSpaced(m.nq(), 10, 40),
                         Eigen::VectorXd::LinSpaced(m.nq(), 60, 20));
                   },
                   nullptr,
                   [](OcpTerm* t, std::mt19937& rng) {
                     std::uniform_real_distribution<double> d(-0.5, 0.5);
                     auto& r = static_cast<JointTrackingTerm*>(t)->reference();
                     for (int i = 0; i < r.size(); ++i) r.data()[i] = d(rng);
                   }});
  cases.push_back({"initial_state",
                   [](const ArmModel& m) {
                     return std::make_unique<InitialStateTerm>(
                         Eigen::VectorXd::LinSpaced(2 * m.nq(), 1e3, 1e4));
                   },
                   nullptr,
                   [](OcpTerm* t, std::mt19937& rng) {
                     std::uniform_real_distribution<double> d(-0.5, 0.5);
                     auto& x = static_cast<InitialStateTerm*>(t)->measurement();
                     for (int i = 0; i < x.size(); ++i) x[i] = d(rng);
                   }});
  cases.push_back({"velocity_regularization",
                   [](const ArmModel& m) {
                     return std::make_unique<VelocityRegularizationTerm>(
                         Eigen::VectorXd::LinSpaced(m.nq(), 1e-4, 5e-4));
                   },
                   nullptr, nullptr});
  cases.push_back({"input_regularization",
                   [](const ArmModel& m) {
                     return std::make_unique<InputRegularizationTerm>(
                         Eigen::VectorXd::LinSpaced(m.nu(), 1e-12, 4e-12));
                   },
                   nullptr, nullptr});
  cases.push_back({"input_rate",
                   [](const ArmModel& m) {
                     return std::make_unique<InputRateTerm>(
                         Eigen::VectorXd::LinSpaced(m.nu(), 1e-11, 3e-11));
                   },
                   nullptr, nullptr});
  return cases;
}

// Node vector scales: q (rad), q̇ (rad/s), pressure states and inputs (Pa).
Eigen::VectorXd NodeScale(const OcpDims& d) {
  Eigen::VectorXd s(d.node_size());
  for (int i = 0; i < d.node_size(); ++i) s[i] = i < d.nq ? 0.5 : (i < 2 * d.nq ? 1.0 : 2e4);
  return s;
}

double Eval(OcpTerm* t, int k, const Eigen::VectorXd& w) { return t->Evaluate(k, w, nullptr, nullptr); }
Eigen::VectorXd Grad(OcpTerm* t, int k, const Eigen::VectorXd& w) {
  Eigen::VectorXd g = Eigen::VectorXd::Zero(w.size());
  t->Evaluate(k, w, &g, nullptr);
  return g;
}

class TermDerivativeTest : public ::testing::TestWithParam<bool> {};  // with pressure states?

TEST_P(TermDerivativeTest, GradientsAndHessiansMatchFiniteDifferences) {
  const ArmModel model = Sopra();
  ArmData data = model.MakeData();
  OcpDims dims;
  dims.horizon = 6;
  dims.nq = model.nq();
  dims.nu = model.nu();
  dims.nx = 2 * dims.nq + (GetParam() ? dims.nu : 0);
  const int nw = dims.node_size();
  const Eigen::VectorXd scale = NodeScale(dims);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> unit(-1, 1);
  int checked_exact = 0, checked_gn = 0;
  for (const auto& c : AllTerms()) {
    SCOPED_TRACE(c.name);
    auto term = c.make(model);
    term->Setup(dims);
    for (int trial = 0; trial < 6; ++trial) {
      if (c.randomize) c.randomize(term.get(), rng);
      Eigen::VectorXd w(nw);
      for (int i = 0; i < nw; ++i) w[i] = scale[i] * unit(rng);
      for (int k : {0, 3, dims.horizon}) {
        if (!term->ActiveAt(k, dims.horizon)) continue;
        const Eigen::VectorXd g = Grad(term.get(), k, w);
        Eigen::MatrixXd H = Eigen::MatrixXd::Zero(nw, nw);
        Eigen::VectorXd g2 = Eigen::VectorXd::Zero(nw);
        const double v = term->Evaluate(k, w, &g2, &H);
        EXPECT_DOUBLE_EQ(v, Eval(term.get(), k, w));
        EXPECT_LT((g2 - g).norm(), 1e-14 * (1 + g.norm()));
        EXPECT_LT((H - H.transpose()).norm(), 1e-12 * (1 + H.norm()));
        // Gradient vs central differences of the value.
        Eigen::VectorXd g_fd(nw);
        for (int i = 0; i < nw; ++i) {
          const double h = 1e-6 * scale[i];
          Eigen::VectorXd wp = w, wm = w;
          wp[i] += h;
          wm[i] -= h;
          g_fd[i] = (Eval(term.get(), k, wp) - Eval(term.get(), k, wm)) / (2 * h);
        }
        const double gtol = 1e-6 * (g.cwiseProduct(scale).cwiseAbs().maxCoeff() + std::abs(v) + 1e-12);
        for (int i = 0; i < nw; ++i)
          EXPECT_NEAR(g[i] * scale[i], g_fd[i] * scale[i], gtol) << "k=" << k << " i=" << i;
        if (term->hessian_kind() == HessianKind::kExact) {
          const Eigen::MatrixXd Hs = scale.asDiagonal() * H * scale.asDiagonal();
          for (int i = 0; i < nw; ++i) {
            const double h = 1e-5 * scale[i];
            Eigen::VectorXd wp = w, wm = w;
            wp[i] += h;
            wm[i] -= h;
            const Eigen::VectorXd col =
                (Grad(term.get(), k, wp) - Grad(term.get(), k, wm)) / (2 * h);
            const Eigen::VectorXd col_s = scale.asDiagonal() * col * scale[i];
            EXPECT_LT((Hs.col(i) - col_s).norm(), 1e-6 * (Hs.norm() + 1e-12)) << "k=" << k;
          }
          ++checked_exact;
        }
      }
    }
    if (term->hessian_kind() == HessianKind::kGaussNewton) {
      // At a point where the task-space gradient vanishes the Gauss-Newton Hessian is exact.
      ASSERT_TRUE(c.make_stationary) << "Gauss-Newton terms need a stationary configuration";
      for (int trial = 0; trial < 4; ++trial) {
        Eigen::VectorXd w(nw);
        for (int i = 0; i < nw; ++i) w[i] = scale[i] * unit(rng);
        Kinematics(model, data, w.head(dims.nq));
        c.make_stationary(term.get(), data.tip);
        for (int k : {0, dims.horizon}) {
          if (!term->ActiveAt(k, dims.horizon)) continue;
          Eigen::MatrixXd H = Eigen::MatrixXd::Zero(nw, nw);
          term->Evaluate(k, w, nullptr, &H);
          EXPECT_LT(Grad(term.get(), k, w).norm(), 1e-9 * (1 + H.norm()));
          EXPECT_GT(H.norm(), 0);
          for (int i = 0; i < nw; ++i) {
            const double h = 1e-5 * scale[i];
            Eigen::VectorXd wp = w, wm = w;
            wp[i] += h;
            wm[i] -= h;
            const Eigen::VectorXd col =
                (Grad(term.get(), k, wp) - Grad(term.get(), k, wm)) / (2 * h);
            EXPECT_LT((H.col(i) - col).norm(), 1e-6 * H.norm()) << "k=" << k << " i=" << i;
          }
          ++checked_gn;
        }
      }
    }
  }
  EXPECT_GT(checked_exact, 0);
  EXPECT_GT(checked_gn, 0);
}

INSTANTIATE_TEST_SUITE_P(StateLayouts, TermDerivativeTest, ::testing::Bool());

TEST(TermTest, TrackingValueIsTheWeightedTipError) {
  const ArmModel model = Sopra();
  ArmData data = model.MakeData();
  TipTrackingTerm term(model, Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(4, 5, 6));
  OcpDims dims{3, 8, 4, 4};
  term.Setup(dims);
  ReferencePreview p;
  p.points = {Eigen::Vector3d(0.01, 0.02, -0.25), Eigen::Vector3d(0.03, 0, -0.26)};
  ASSERT_TRUE(term.SetReference(p));
  Eigen::VectorXd w = Eigen::VectorXd::Zero(dims.node_size());
  w.head(4) << 0.1, -0.2, 0.3, 0.05;
  Kinematics(model, data, w.head(4));
  const Eigen::Vector3d e0 = data.tip - p.points[0], e3 = data.tip - p.points[1];
  EXPECT_NEAR(term.Evaluate(0, w, nullptr, nullptr),
              e0.dot(Eigen::Vector3d(1, 2, 3).cwiseProduct(e0)), 1e-15);
  // k = N uses the terminal weight and holds the last preview point.
  EXPECT_NEAR(term.Evaluate(3, w, nullptr, nullptr),
              e3.dot(Eigen::Vector3d(4, 5, 6).cwiseProduct(e3)), 1e-15);
  p.points[0].x() = std::nan("");
  EXPECT_FALSE(term.SetReference(p));
}

// The tip term's second-order model: the Gauss-Newton Hessian plus the PSD part of what
// Gauss-Newton drops. Checked against the exact Hessian by central differences of the exact
// gradient (independent of the term's own differences of the Jacobian): the added part is the PSD
// projection of (exact − Gauss-Newton), value and gradient are unchanged, and on a reference the
// tip cannot reach the dropped part is not small (the case it is for).
TEST(TermTest, TipSecondOrderModelAddsThePsdPartOfTheDroppedCurvature) {
  const ArmModel model = Sopra();
  OcpDims dims;
  dims.horizon = 3, dims.nq = 4, dims.nx = 8, dims.nu = 4;
  TipTrackingTerm gn(model, Eigen::Vector3d(500, 300, 700), Eigen::Vector3d(500, 300, 700));
  TipTrackingTerm so(model, Eigen::Vector3d(500, 300, 700), Eigen::Vector3d(500, 300, 700));
  gn.Setup(dims);
  so.Setup(dims);
  so.set_second_order(true);
  ReferencePreview far;
  far.points = {Eigen::Vector3d(0.25, -0.1, -0.1)};  // far outside the workspace
  ASSERT_TRUE(gn.SetReference(far));
  ASSERT_TRUE(so.SetReference(far));
  const int nw = dims.node_size(), nq = dims.nq;
  for (const Eigen::Vector4d& q :
       {Eigen::Vector4d(0.3, -0.2, 0.4, 0.1), Eigen::Vector4d(-0.5, 0.6, 0.2, -0.3)}) {
    Eigen::VectorXd w = Eigen::VectorXd::Zero(nw);
    w.head(4) = q;
    Eigen::VectorXd g_gn = Eigen::VectorXd::Zero(nw), g_so = g_gn;
    Eigen::MatrixXd H_gn = Eigen::MatrixXd::Zero(nw, nw), H_so = H_gn;
    const double v_gn = gn.Evaluate(1, w, &g_gn, &H_gn);
    const double v_so = so.Evaluate(1, w, &g_so, &H_so);
    EXPECT_EQ(v_gn, v_so);
    EXPECT_EQ((g_gn - g_so).cwiseAbs().maxCoeff(), 0.0);
    // Exact Hessian: central differences of the (exact) gradient.
    Eigen::MatrixXd H(nq, nq);
    const double h = 1e-6;
    for (int j = 0; j < nq; ++j) {
      Eigen::VectorXd wp = w, wm = w, gp = Eigen::VectorXd::Zero(nw), gm = gp;
      wp[j] += h;
      wm[j] -= h;
      gn.Evaluate(1, wp, &gp, nullptr);
      gn.Evaluate(1, wm, &gm, nullptr);
      H.col(j) = (gp - gm).head(nq) / (2 * h);
    }
    H = 0.5 * (H + H.transpose()).eval();
    const Eigen::MatrixXd dropped = H - H_gn.topLeftCorner(nq, nq);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(dropped);
    const Eigen::MatrixXd psd = es.eigenvectors() *
                                es.eigenvalues().cwiseMax(0.0).asDiagonal() *
                                es.eigenvectors().transpose();
    const double scale = H.cwiseAbs().maxCoeff();
    EXPECT_GT(dropped.cwiseAbs().maxCoeff(), 0.05 * scale);  // not a Gauss-Newton-exact case
    EXPECT_LT((H_so.topLeftCorner(nq, nq) - H_gn.topLeftCorner(nq, nq) - psd).cwiseAbs().maxCoeff(),
              1e-5 * scale);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> added(H_so.topLeftCorner(nq, nq) -
                                                         H_gn.topLeftCorner(nq, nq));
    EXPECT_GE(added.eigenvalues().minCoeff(), -1e-8 * scale);  // never less than Gauss-Newton
    // Only the q block changes.
    EXPECT_EQ((H_so - H_gn).rightCols(nw - nq).cwiseAbs().maxCoeff(), 0.0);
  }
}

// The tip term's kept kinematics (Prepare, then Evaluate at the same q) give exactly what a
// term that never kept any computes: value, gradient and Hessian bit for bit, with and without
// the second order, also after the reference moved in between (the MPC's tip offset moves it
// at the measurement). A different q at a prepared node is recomputed, not reused.
TEST(TermTest, TipKinematicsKeptByPrepareGiveTheFreshTermsResultsBitForBit) {
  const ArmModel model = Sopra();
  OcpDims dims;
  dims.horizon = 3, dims.nq = 4, dims.nx = 8, dims.nu = 4;
  const int nw = dims.node_size();
  for (bool second : {false, true}) {
    TipTrackingTerm kept(model, Eigen::Vector3d(500, 300, 700), Eigen::Vector3d(900, 800, 700));
    kept.Setup(dims);
    kept.set_second_order(second);
    ReferencePreview ref;
    ref.points = {Eigen::Vector3d(0.25, -0.1, -0.1), Eigen::Vector3d(0.02, 0.05, -0.24)};
    ASSERT_TRUE(kept.SetReference(ref));
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(-0.6, 0.6);
    std::vector<Eigen::VectorXd> ws;
    for (int k = 0; k <= dims.horizon; ++k) {
      Eigen::VectorXd w = Eigen::VectorXd::Zero(nw);
      for (int i = 0; i < nw; ++i) w[i] = u(rng);
      kept.Prepare(k, w);
      ws.push_back(w);
    }
    EXPECT_EQ(kept.reused_kinematics(), 0);
    ref.points[0] += Eigen::Vector3d(0.01, -0.02, 0.005);  // moved after the preparation
    ASSERT_TRUE(kept.SetReference(ref));
    for (int k = 0; k <= dims.horizon; ++k) {
      for (bool other_q : {false, true}) {
        Eigen::VectorXd w = ws[k];
        if (other_q) w[k % 4] += 1e-9;
        TipTrackingTerm fresh(model, Eigen::Vector3d(500, 300, 700), Eigen::Vector3d(900, 800, 700));
        fresh.Setup(dims);
        fresh.set_second_order(second);
        ASSERT_TRUE(fresh.SetReference(ref));
        Eigen::VectorXd g1 = Eigen::VectorXd::Zero(nw), g2 = g1;
        Eigen::MatrixXd H1 = Eigen::MatrixXd::Zero(nw, nw), H2 = H1;
        const long before = kept.reused_kinematics();
        const double v1 = kept.Evaluate(k, w, &g1, &H1);
        EXPECT_EQ(kept.reused_kinematics() - before, other_q ? 0 : 1) << "node " << k;
        const double v2 = fresh.Evaluate(k, w, &g2, &H2);
        EXPECT_EQ(v1, v2) << "node " << k << " second " << second << " other q " << other_q;
        EXPECT_EQ((g1 - g2).cwiseAbs().maxCoeff(), 0.0) << "node " << k;
        EXPECT_EQ((H1 - H2).cwiseAbs().maxCoeff(), 0.0) << "node " << k;
        if (other_q) kept.Prepare(k, ws[k]);  // back to the prepared q for the next case
      }
    }
  }
  // Kinematics kept without the second order are recomputed when a Hessian needs it.
  TipTrackingTerm term(model, Eigen::Vector3d(500, 300, 700), Eigen::Vector3d(500, 300, 700));
  term.Setup(dims);
  ReferencePreview ref;
  ref.points = {Eigen::Vector3d(0.25, -0.1, -0.1)};
  ASSERT_TRUE(term.SetReference(ref));
  Eigen::VectorXd w = Eigen::VectorXd::Zero(nw);
  w.head(4) << 0.3, -0.2, 0.4, 0.1;
  term.Evaluate(1, w, nullptr, nullptr);
  term.set_second_order(true);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(nw);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(nw, nw), H_fresh = H;
  const long before = term.reused_kinematics();
  term.Evaluate(1, w, &g, &H);
  EXPECT_EQ(term.reused_kinematics(), before);
  TipTrackingTerm fresh(model, Eigen::Vector3d(500, 300, 700), Eigen::Vector3d(500, 300, 700));
  fresh.Setup(dims);
  fresh.set_second_order(true);
  ASSERT_TRUE(fresh.SetReference(ref));
  g.setZero();
  fresh.Evaluate(1, w, &g, &H_fresh);
  EXPECT_EQ((H - H_fresh).cwiseAbs().maxCoeff(), 0.0);
}

// The assembled problem: cost gradient vs finite differences over all of z (with every term), and
// the Hessian of an exact-Hessian problem vs finite differences of the gradient (checks the
// overlapping u_{k−1} blocks and that u_{−1}, u_N derivatives are dropped).
// The obstacle penalty's convex Hessian model (what the structured back-end asks for) is
// positive semi-definite where the exact one is not, keeps the exact curvature along d = E − o
// outside the bump's inflection radius, and leaves value and gradient alone. The model is
// J_ᵀ P J with P the per-obstacle PSD part of ∇²_E φ, so it is checked against P computed here.
TEST(TermTest, ObstacleConvexHessianIsThePsdPartOfThePenaltysCurvature) {
  const ArmModel model = Sopra();
  OcpDims dims;
  dims.horizon = 3, dims.nq = 4, dims.nx = 8, dims.nu = 4;
  ObstacleTerm exact(model, 2.0, 400.0), convex(model, 2.0, 400.0);
  exact.Setup(dims);
  convex.Setup(dims);
  EXPECT_FALSE(exact.convex());
  convex.RequestConvexHessian();
  EXPECT_TRUE(convex.convex());
  ArmData data = model.MakeData();
  Eigen::VectorXd w = Eigen::VectorXd::Zero(dims.node_size());
  w.head(4) << 0.3, -0.2, 0.4, 0.1;
  Kinematics(model, data, w.head(4));
  // One obstacle 3 cm away, inside the inflection radius 1/√(2l) = 3.54 cm (curvature negative
  // along d too: P = 0), and one 6 cm away (positive along d).
  const Eigen::Vector3d near = data.tip + Eigen::Vector3d(0.03, 0.0, 0.0);
  const Eigen::Vector3d far = data.tip + Eigen::Vector3d(0.0, 0.0, -0.06);
  for (const auto& centers : {std::vector<Eigen::Vector3d>{near}, std::vector<Eigen::Vector3d>{far},
                              std::vector<Eigen::Vector3d>{near, far}}) {
    exact.centers() = convex.centers() = centers;
    Eigen::VectorXd ge = Eigen::VectorXd::Zero(w.size()), gc = ge;
    Eigen::MatrixXd He = Eigen::MatrixXd::Zero(w.size(), w.size()), Hc = He;
    EXPECT_DOUBLE_EQ(exact.Evaluate(0, w, &ge, &He), convex.Evaluate(0, w, &gc, &Hc));
    EXPECT_LT((ge - gc).cwiseAbs().maxCoeff(), 1e-15 * (1 + ge.cwiseAbs().maxCoeff()));
    Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
    for (const auto& o : centers) {
      const Eigen::Vector3d d = data.tip - o;
      const double phi = 2.0 * std::exp(-400.0 * d.squaredNorm());
      const double along = phi * (4 * 400.0 * 400.0 * d.squaredNorm() - 2 * 400.0);
      P += std::max(0.0, along) * d.normalized() * d.normalized().transpose();
    }
    const Eigen::MatrixXd& J = data.tip_jacobian;
    const Eigen::MatrixXd expected = J.transpose() * P * J;
    EXPECT_LT((Hc.topLeftCorner(4, 4) - expected).cwiseAbs().maxCoeff(),
              1e-10 * (1 + expected.cwiseAbs().maxCoeff()));
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> ec(Hc), ee(He);
    EXPECT_GE(ec.eigenvalues().minCoeff(), -1e-10 * (1 + Hc.cwiseAbs().maxCoeff()));
    EXPECT_LT(ee.eigenvalues().minCoeff(), 0.0);  // the exact one is indefinite here
  }
}

TEST(OcpTest, AssembledGradientAndHessianMatchFiniteDifferences) {
  const ArmModel model = Sopra();
  OcpDims dims{4, 8, 4, 4};
  auto build = [&](bool with_kinematic_terms) {
    auto ocp = std::make_unique<Ocp>(dims);
    if (with_kinematic_terms) {
      auto* t = ocp->Add(std::make_unique<TipTrackingTerm>(model, Eigen::Vector3d::Constant(500),
                                                           Eigen::Vector3d::Constant(800)));
      ReferencePreview p;
      p.points = {Eigen::Vector3d(0.05, 0.02, -0.25)};
      t->SetReference(p);
      auto* o = ocp->Add(std::make_unique<ObstacleTerm>(model, 1.0, 400.0));
      o->centers() = {Eigen::Vector3d(0.03, 0.0, -0.26)};
    }
    auto* j = ocp->Add(std::make_unique<JointTrackingTerm>(Eigen::VectorXd::Constant(4, 30),
                                                           Eigen::VectorXd::Constant(4, 60)));
    j->reference().setConstant(0.1);
    ocp->Add(std::make_unique<VelocityRegularizationTerm>(Eigen::VectorXd::Constant(4, 1e-3)));
    ocp->Add(std::make_unique<InputRegularizationTerm>(Eigen::VectorXd::Constant(4, 1e-11)));
    ocp->Add(std::make_unique<InputRateTerm>(Eigen::VectorXd::Constant(4, 3e-11)));
    ocp->u_prev = Eigen::Vector4d(1000, -2000, 500, 300);
    return ocp;
  };
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(-1, 1);
  const int nz = dims.num_vars();
  Eigen::VectorXd scale(nz), z(nz);
  for (int i = 0; i < nz; ++i) {
    scale[i] = i < dims.u_offset(0) ? ((i % 8) < 4 ? 0.4 : 1.0) : 1e4;
    z[i] = scale[i] * unit(rng);
  }
  for (bool kin : {true, false}) {
    auto ocp = build(kin);
    Eigen::VectorXd g;
    std::vector<double> hv(ocp->hessian_nonzeros());
    ocp->Evaluate(z, &g, hv.data());
    for (int i = 0; i < nz; ++i) {
      const double h = 1e-6 * scale[i];
      Eigen::VectorXd zp = z, zm = z;
      zp[i] += h;
      zm[i] -= h;
      const double fd = (ocp->Cost(zp) - ocp->Cost(zm)) / (2 * h);
      EXPECT_NEAR(g[i] * scale[i], fd * scale[i], 1e-6 * (1 + g.cwiseProduct(scale).cwiseAbs().maxCoeff()));
    }
    if (kin) continue;
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(nz, nz);
    for (int e = 0; e < ocp->hessian_nonzeros(); ++e) {
      ASSERT_GE(ocp->hessian_rows()[e], ocp->hessian_cols()[e]);
      H(ocp->hessian_rows()[e], ocp->hessian_cols()[e]) += hv[e];
      if (ocp->hessian_rows()[e] != ocp->hessian_cols()[e])
        H(ocp->hessian_cols()[e], ocp->hessian_rows()[e]) += hv[e];
    }
    for (int i = 0; i < nz; ++i) {
      const double h = 1e-4 * scale[i];
      Eigen::VectorXd zp = z, zm = z, gp, gm;
      zp[i] += h;
      zm[i] -= h;
      ocp->Evaluate(zp, &gp, nullptr);
      ocp->Evaluate(zm, &gm, nullptr);
      const Eigen::VectorXd col = (gp - gm) / (2 * h);
      for (int j = 0; j < nz; ++j)
        EXPECT_NEAR(H(j, i) * scale[i] * scale[j], col[j] * scale[i] * scale[j], 1e-7)
            << "(" << j << ", " << i << ")";
    }
  }
}

// Ipopt on an equality-constrained QP (dynamics rows only, exact quadratic terms) against the
// solution of its KKT system computed here with a dense LU.
TEST(IpoptSolverTest, MatchesDenseKktSolutionOfEqualityConstrainedQp) {
  const ArmModel model = Sopra();
  OcpDims dims{5, 8, 4, 4};
  Ocp ocp(dims);
  auto* j = ocp.Add(std::make_unique<JointTrackingTerm>(Eigen::VectorXd::Constant(4, 30),
                                                        Eigen::VectorXd::Constant(4, 60)));
  j->reference().setConstant(0.2);
  ocp.Add(std::make_unique<VelocityRegularizationTerm>(Eigen::VectorXd::Constant(4, 1e-2)));
  ocp.Add(std::make_unique<InputRegularizationTerm>(Eigen::VectorXd::Constant(4, 1e-10)));
  ocp.Add(std::make_unique<InputRateTerm>(Eigen::VectorXd::Constant(4, 1e-9)));
  ocp.u_prev = Eigen::Vector4d(2000, 0, -1000, 500);
  // x+ = Ad x + Bd u + wd with a random stable Ad; x_0 pinned by a row.
  std::mt19937 rng(5);
  std::normal_distribution<double> n;
  LinearModel lm;
  lm.Ad = Eigen::MatrixXd::Identity(8, 8);
  for (int a = 0; a < 8; ++a)
    for (int b = 0; b < 8; ++b) lm.Ad(a, b) += 0.05 * n(rng);
  lm.Bd = Eigen::MatrixXd::Zero(8, 4);
  for (int a = 0; a < 8; ++a)
    for (int b = 0; b < 4; ++b) lm.Bd(a, b) = 2e-6 * n(rng);
  lm.wd = Eigen::VectorXd::Constant(8, 0.01);
  MpcConstraintOptions co;
  co.initial_box_q = Eigen::VectorXd::Zero(4);
  co.initial_box_dq = Eigen::VectorXd::Zero(4);
  co.du_max_pa = 1e9;
  co.pressure_limits = "box";
  co.pressure_box_pa = 1e9;
  co.terminal_zero_velocity = false;
  MpcConstraintBuilder builder(model, dims, co);
  const Eigen::VectorXd x0 = Eigen::VectorXd::LinSpaced(8, -0.1, 0.1);
  builder.Build(lm, x0, ocp.u_prev, &ocp);
  // Dense KKT: min ½zᵀHz + gᵀz s.t. G z = b (dynamics rows + x_0 = x0).
  const int nz = dims.num_vars();
  Eigen::VectorXd zero = Eigen::VectorXd::Zero(nz), g0;
  std::vector<double> hv(ocp.hessian_nonzeros());
  ocp.Evaluate(zero, &g0, hv.data());
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(nz, nz);
  for (int e = 0; e < ocp.hessian_nonzeros(); ++e) {
    H(ocp.hessian_rows()[e], ocp.hessian_cols()[e]) += hv[e];
    if (ocp.hessian_rows()[e] != ocp.hessian_cols()[e])
      H(ocp.hessian_cols()[e], ocp.hessian_rows()[e]) += hv[e];
  }
  const int m_dyn = dims.horizon * dims.nx;
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(m_dyn + 8, nz);
  Eigen::VectorXd b(m_dyn + 8);
  const auto& c = ocp.constraints;
  for (int e = 0; e < c.num_nonzeros(); ++e)
    if (c.row[e] < m_dyn) G(c.row[e], c.col[e]) += c.value[e];
  b.head(m_dyn) = c.lower.head(m_dyn);
  for (int i = 0; i < 8; ++i) G(m_dyn + i, i) = 1;
  b.tail(8) = x0;
  Eigen::MatrixXd KKT = Eigen::MatrixXd::Zero(nz + G.rows(), nz + G.rows());
  KKT.topLeftCorner(nz, nz) = H;
  KKT.topRightCorner(nz, G.rows()) = G.transpose();
  KKT.bottomLeftCorner(G.rows(), nz) = G;
  Eigen::VectorXd rhs(nz + G.rows());
  rhs << -g0, b;
  const Eigen::VectorXd z_ref = KKT.fullPivLu().solve(rhs).head(nz);

  IpoptOptions io;
  io.tol = 1e-10;
  IpoptSolver solver(io);
  OcpSolution sol;
  ASSERT_EQ(solver.Solve(ocp, &sol), SolveStatus::kSolved);
  EXPECT_LT(sol.max_violation, 1e-8);
  for (int i = 0; i < nz; ++i) {
    const double s = i < dims.u_offset(0) ? 1e-6 : 1e-2;  // rad vs Pa
    EXPECT_NEAR(sol.z[i], z_ref[i], s) << i;
  }
  // Warm start (primal and multipliers) from the solution converges in fewer iterations.
  const int cold = sol.iterations;
  io.warm_start_multipliers = true;
  IpoptSolver warm_solver(io);
  OcpSolution again = sol;
  ASSERT_TRUE(again.has_multipliers);
  ASSERT_EQ(warm_solver.Solve(ocp, &again), SolveStatus::kSolved);
  EXPECT_LT(again.iterations, cold);
  EXPECT_LT((again.z - sol.z).cwiseAbs().maxCoeff(), 1e-2);
}

TEST(IpoptSolverTest, IterationCapIsReported) {
  const ArmModel model = Sopra();
  OcpDims dims{5, 8, 4, 4};
  Ocp ocp(dims);
  auto* t = ocp.Add(std::make_unique<TipTrackingTerm>(model, Eigen::Vector3d::Constant(500),
                                                      Eigen::Vector3d::Constant(500)));
  ReferencePreview p;
  p.points = {Eigen::Vector3d(0.1, 0.05, -0.22)};
  t->SetReference(p);
  ocp.z_lower.head(8).setConstant(-0.01);
  ocp.z_upper.head(8).setConstant(0.01);
  IpoptOptions io;
  io.max_iter = 1;
  IpoptSolver solver(io);
  OcpSolution sol;
  EXPECT_EQ(solver.Solve(ocp, &sol), SolveStatus::kIterationLimit);
  EXPECT_EQ(sol.z.size(), dims.num_vars());
}

// Dynamics rows with an input delay of one whole step plus a fraction: a rollout of
// x_{k+1} = A x_k + B_d u_{k−1} + B_1 u_{k−2} + w, with the already-applied commands for negative
// indices, satisfies them; using the undelayed inputs instead does not.
TEST(MpcConstraintsTest, DelayedInputRowsMatchADelayedRollout) {
  const ArmModel model = Sopra();
  OcpDims dims{6, 8, 4, 4};
  Ocp ocp(dims);
  MpcConstraintOptions co;
  co.initial_box_q = Eigen::VectorXd::Constant(4, 0.01);
  co.initial_box_dq = Eigen::VectorXd::Constant(4, 0.1);
  co.terminal_zero_velocity = false;
  co.du_max_pa = 1e9;
  MpcConstraintBuilder b(model, dims, co);
  std::mt19937 rng(9);
  std::normal_distribution<double> n;
  LinearModel lm;
  lm.Ad = Eigen::MatrixXd::Identity(8, 8);
  lm.Bd = Eigen::MatrixXd::Zero(8, 4);
  Eigen::MatrixXd B1 = Eigen::MatrixXd::Zero(8, 4);
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 4; ++j) lm.Bd(i, j) = 1e-6 * n(rng), B1(i, j) = 1e-6 * n(rng);
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j) lm.Ad(i, j) += 0.05 * n(rng);
  lm.wd = Eigen::VectorXd::Constant(8, 0.002);
  Eigen::MatrixXd past(4, 2);  // applied 1 and 2 steps ago
  past.col(0) << 1000, 2000, -500, 0;
  past.col(1) << 800, 1500, -300, 100;
  const Eigen::VectorXd x0 = Eigen::VectorXd::Constant(8, 0.02);
  b.Build(lm, x0, past.col(0), &ocp, B1, 1, past);
  Eigen::VectorXd z(dims.num_vars());
  z.head(8) = x0;
  auto u = [&](int j) -> Eigen::VectorXd {
    if (j >= 0) return z.segment(dims.u_offset(j), 4);
    return past.col(-j - 1);
  };
  for (int k = 0; k < 6; ++k) z.segment(dims.u_offset(k), 4) = Eigen::Vector4d(100 * k, -50 * k, 30, 0);
  for (int k = 0; k < 6; ++k)
    z.segment(dims.x_offset(k + 1), 8) =
        lm.Ad * z.segment(dims.x_offset(k), 8) + lm.Bd * u(k - 1) + B1 * u(k - 2) + lm.wd;
  ocp.z_lower.segment(dims.u_offset(0), 4).setConstant(-kInfinity);
  ocp.z_upper.segment(dims.u_offset(0), 4).setConstant(kInfinity);
  EXPECT_LT(ocp.MaxViolation(z), 1e-12);
  for (int k = 0; k < 6; ++k)
    z.segment(dims.x_offset(k + 1), 8) =
        lm.Ad * z.segment(dims.x_offset(k), 8) + lm.Bd * u(k) + B1 * u(k - 1) + lm.wd;
  EXPECT_GT(ocp.MaxViolation(z), 1e-6);
}

TEST(IpoptSolverTest, WallTimeCapIsReported) {
  const ArmModel model = Sopra();
  OcpDims dims{5, 8, 4, 4};
  Ocp ocp(dims);
  auto* t = ocp.Add(std::make_unique<TipTrackingTerm>(model, Eigen::Vector3d::Constant(500),
                                                      Eigen::Vector3d::Constant(500)));
  ReferencePreview p;
  p.points = {Eigen::Vector3d(0.1, 0.05, -0.22)};
  t->SetReference(p);
  IpoptOptions io;
  io.max_wall_time_s = 1e-9;
  IpoptSolver solver(io);
  OcpSolution sol;
  EXPECT_EQ(solver.Solve(ocp, &sol), SolveStatus::kTimeLimit);
}

TEST(MpcConstraintsTest, RowsEncodeDynamicsRatesHexagonAndBounds) {
  const ArmModel model = Sopra();
  for (const std::string steps : {"quarter", "all"}) {
    OcpDims dims{7, 8, 4, 4};
    Ocp ocp(dims);
    MpcConstraintOptions co;
    co.initial_box_q = Eigen::Vector4d(0.004, 0.002, 0.006, 0.006);
    co.initial_box_dq = Eigen::Vector4d(0.15, 0.15, 0.5, 0.5);
    co.pressure_steps = steps;
    MpcConstraintBuilder b(model, dims, co);
    EXPECT_EQ(b.num_pressure_steps(), steps == "all" ? 7 : 2);  // ⌈7/4⌉ = 2
    LinearModel lm;
    lm.Ad = Eigen::MatrixXd::Identity(8, 8) * 0.9;
    lm.Bd = Eigen::MatrixXd::Constant(8, 4, 1e-6);
    lm.wd = Eigen::VectorXd::Constant(8, 0.001);
    const Eigen::VectorXd x0 = Eigen::VectorXd::Constant(8, 0.05);
    const Eigen::Vector4d u_prev(1000, 2000, -3000, 0);
    b.Build(lm, x0, u_prev, &ocp);
    EXPECT_EQ(ocp.constraints.num_rows(), 7 * 8 + 6 * 4 + b.num_pressure_steps() * 12);
    // A rollout with admissible inputs is feasible...
    Eigen::VectorXd z(dims.num_vars());
    z.head(8) = x0;
    Eigen::Vector4d u = u_prev;
    for (int k = 0; k < 7; ++k) {
      u += Eigen::Vector4d(500, -500, 300, 100);
      z.segment(dims.u_offset(k), 4) = u;
      z.segment(dims.x_offset(k + 1), 8) = lm.Ad * z.segment(dims.x_offset(k), 8) + lm.Bd * u + lm.wd;
    }
    // ... except for the terminal q̇_N = 0 bound, which the rollout does not meet.
    EXPECT_GT(ocp.MaxViolation(z), 1e-3);
    for (int i = 4; i < 8; ++i) ocp.z_lower[dims.x_offset(7) + i] = -kInfinity;
    for (int i = 4; i < 8; ++i) ocp.z_upper[dims.x_offset(7) + i] = kInfinity;
    EXPECT_LT(ocp.MaxViolation(z), 1e-12);
    // Rate limit from the applied command, between steps, and the hexagon.
    Eigen::VectorXd z2 = z;
    z2[dims.u_offset(0)] = u_prev[0] + co.du_max_pa * 1.01;
    EXPECT_GT(ocp.MaxViolation(z2), 0);
    z2 = z;
    z2[dims.u_offset(4)] += co.du_max_pa * 2.5;
    EXPECT_GT(ocp.MaxViolation(z2), 1.0);  // 1.5·Δu_max beyond, relative to Δu_max
    // Hexagon rows of step 1: (62 kPa, 0) is reachable (p_max = 65 kPa), (70 kPa, 0) is not.
    const int hex0 = 7 * 8 + 6 * 4 + 12;  // rows of step 1
    Eigen::VectorXd g(ocp.constraints.num_rows());
    auto hex_excess = [&](const Eigen::VectorXd& zz) {
      ocp.ConstraintValues(zz, g);
      double e = -kInfinity;
      for (int r = hex0; r < hex0 + 12; ++r) e = std::max(e, g[r] - ocp.constraints.upper[r]);
      return e;
    };
    z2 = z;
    z2.segment(dims.u_offset(1), 2) << 62000, 0;
    EXPECT_LT(hex_excess(z2), 0);
    z2.segment(dims.u_offset(1), 2) << 70000, 0;
    EXPECT_GT(hex_excess(z2), 0);
    // Initial box.
    for (int i = 0; i < 8; ++i) {
      const double box = i < 4 ? co.initial_box_q[i] : co.initial_box_dq[i - 4];
      EXPECT_DOUBLE_EQ(ocp.z_lower[i], x0[i] - box);
      EXPECT_DOUBLE_EQ(ocp.z_upper[i], x0[i] + box);
    }
    for (int i = 0; i < 4; ++i) {
      EXPECT_DOUBLE_EQ(ocp.z_lower[dims.u_offset(0) + i], ocp.u_prev[i] - co.du_max_pa);
    }
  }
}

// The lab's code (MPC_robust, N = 7): the ±box and u_{k+1} − u_k only for k < ⌊7/4⌋ = 1, that is the
// box on u_0 and the rates u_0 − u_prev and u_1 − u_0; every later input is free.
TEST(MpcConstraintsTest, TheLabsStepsBoxOnlyTheFirstInputAndLimitOnlyItsRates) {
  const ArmModel model = Sopra();
  OcpDims dims{7, 8, 4, 4};
  MpcConstraintOptions co;
  co.initial_box_q = Eigen::Vector4d(0.004, 0.002, 0.006, 0.006);
  co.initial_box_dq = Eigen::Vector4d(0.15, 0.15, 0.5, 0.5);
  co.pressure_limits = "box";
  co.pressure_box_pa = 50000;
  co.du_max_pa = 2000;
  co.pressure_steps = "quarter_floor";
  co.rate_steps = "pressure_steps";
  std::string why;
  ASSERT_TRUE(co.IsValid(4, &why)) << why;
  MpcConstraintBuilder b(model, dims, co);
  EXPECT_EQ(b.num_pressure_steps(), 1);
  EXPECT_EQ(b.num_rate_steps(), 1);
  for (int n : {1, 3, 4, 8, 9}) {  // max(1, ⌊N/4⌋), and the rate rows stop at N − 1
    MpcConstraintBuilder bn(model, OcpDims{n, 8, 4, 4}, co);
    EXPECT_EQ(bn.num_pressure_steps(), std::max(1, n / 4)) << n;
    EXPECT_EQ(bn.num_rate_steps(), std::min(n - 1, std::max(1, n / 4))) << n;
  }
  LinearModel lm;
  lm.Ad = Eigen::MatrixXd::Identity(8, 8) * 0.9;
  lm.Bd = Eigen::MatrixXd::Constant(8, 4, 1e-6);
  lm.wd = Eigen::VectorXd::Constant(8, 0.001);
  const Eigen::VectorXd x0 = Eigen::VectorXd::Constant(8, 0.05);
  const Eigen::Vector4d u_prev(1000, 2000, -3000, 0);
  Ocp ocp(dims);
  b.Build(lm, x0, u_prev, &ocp);
  EXPECT_EQ(ocp.constraints.num_rows(), 7 * 8 + 1 * 4);
  for (int i = 0; i < 4; ++i) {
    EXPECT_DOUBLE_EQ(ocp.z_lower[dims.u_offset(0) + i], std::max(-50000.0, u_prev[i] - 2000));
    EXPECT_DOUBLE_EQ(ocp.z_upper[dims.u_offset(0) + i], std::min(50000.0, u_prev[i] + 2000));
    for (int k = 1; k < 7; ++k) {  // later inputs: no bound at all
      EXPECT_EQ(ocp.z_lower[dims.u_offset(k) + i], -kInfinity);
      EXPECT_EQ(ocp.z_upper[dims.u_offset(k) + i], kInfinity);
    }
  }
  // A plan that jumps 10 Δu_max from u_1 to u_2 and leaves the box after step 0 is feasible
  // (the terminal q̇_N = 0 bound aside); the same jump between u_0 and u_1 is not.
  auto rollout = [&](int jump_at) {
    Eigen::VectorXd z(dims.num_vars());
    z.head(8) = x0;
    Eigen::Vector4d u = u_prev;
    for (int k = 0; k < 7; ++k) {
      u += Eigen::Vector4d(500, -500, 300, 100);
      if (k == jump_at) u += Eigen::Vector4d::Constant(10 * co.du_max_pa + 60000);
      z.segment(dims.u_offset(k), 4) = u;
      z.segment(dims.x_offset(k + 1), 8) = lm.Ad * z.segment(dims.x_offset(k), 8) + lm.Bd * u + lm.wd;
    }
    return z;
  };
  for (int i = 4; i < 8; ++i) ocp.z_lower[dims.x_offset(7) + i] = -kInfinity;
  for (int i = 4; i < 8; ++i) ocp.z_upper[dims.x_offset(7) + i] = kInfinity;
  EXPECT_LT(ocp.MaxViolation(rollout(2)), 1e-12);
  EXPECT_GT(ocp.MaxViolation(rollout(1)), 1.0);
  co.pressure_steps = "quarter_fl";
  EXPECT_FALSE(co.IsValid(4, &why));
  co.pressure_steps = "quarter";
  co.rate_steps = "first";
  EXPECT_FALSE(co.IsValid(4, &why));
  EXPECT_NE(why.find("rate_steps"), std::string::npos) << why;
}

}  // namespace
}  // namespace softmpc
