// A known linear system in the Koopman model's coordinates (model/koopman_model.h), for the
// EDMD and Koopman MPC tests: q_{k+1} = A q_k + B u_k, tip = C q, u in Pa around 0 (inside the
// sopra arm's hexagons for |u| ≲ 2e4 Pa), q of a few 0.1 rad.
#pragma once

#include <Eigen/Core>
#include <random>

#include "arm_fixtures.h"
#include "identification/koopman_fit.h"
#include "model/actuation.h"
#include "model/koopman_model.h"

namespace softmpc::testing {

struct LinearPlant {
  Eigen::MatrixXd A, B, C;
  static LinearPlant Make(int nq, int nu) {
    std::mt19937_64 rng(11);
    std::normal_distribution<double> n(0.0, 1.0);
    LinearPlant p;
    p.A = Eigen::MatrixXd::Identity(nq, nq) * 0.9;
    p.B.resize(nq, nu);
    p.C.resize(3, nq);
    for (int i = 0; i < nq; ++i) {
      for (int j = 0; j < nq; ++j) p.A(i, j) += 0.03 * n(rng);
      for (int j = 0; j < nu; ++j) p.B(i, j) = 1e-6 * n(rng);
    }
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < nq; ++j) p.C(i, j) = 0.1 * n(rng);
    return p;
  }
  /// The true model in the smallest dictionary (z = q).
  KoopmanModel TrueModel(double dt_s) const {
    KoopmanModel m;
    m.dictionary.nq = static_cast<int>(A.rows());
    m.dictionary.nu = static_cast<int>(B.cols());
    m.dictionary.constant = false;
    m.dictionary.pressures = false;
    m.dictionary.delays = 0;
    m.dt_s = dt_s;
    m.A = A;
    m.B = B;
    m.C = C;
    return m;
  }
  /// A run of `steps` under random inputs (Pa, ±2e4), lifted with `d` (pressures: the
  /// command), as snapshots; tip = C q.
  KoopmanSnapshots Snapshots(const KoopmanDictionary& d, int steps, std::uint64_t seed) const {
    const int nq = static_cast<int>(A.rows()), nu = static_cast<int>(B.cols());
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-2e4, 2e4);
    KoopmanTrack t;
    t.time = Eigen::VectorXd::LinSpaced(steps, 0, steps - 1);
    t.q.resize(steps, nq);
    t.command.resize(steps, nu);
    Eigen::VectorXd q = Eigen::VectorXd::Zero(nq);
    for (int k = 0; k < steps; ++k) {
      for (int j = 0; j < nu; ++j) t.command(k, j) = u(rng);
      t.q.row(k) = q.transpose();
      q = A * q + B * t.command.row(k).transpose();
    }
    t.pressure = t.command;
    const ArmModel arm = ShippedArm("sopra.yaml");  // tips replaced below
    KoopmanSnapshots s = MakeSnapshots(arm, d, {t});
    for (int c = 0; c < s.size(); ++c) s.tip.col(c) = C * s.Z.block(d.q_index(), c, nq, 1);
    return s;
  }
};

}  // namespace softmpc::testing
