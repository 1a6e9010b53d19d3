// The learned models' test fixtures: a known linear system in the Koopman model's coordinates
// (model/koopman_model.h), for the EDMD and Koopman MPC tests: q_{k+1} = A q_k + B u_k,
// tip = C q, u in Pa around 0 (inside the sopra arm's hexagons for |u| ≲ 2e4 Pa), q of a few
// 0.1 rad; and what the shipped models' provenance is checked against (data/sopra's split).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <random>
#include <set>
#include <string>
#include <yaml-cpp/yaml.h>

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
    m.dictionary = StateDictionary(static_cast<int>(A.rows()), static_cast<int>(B.cols()), false);
    m.dt_s = dt_s;
    m.A = A;
    m.B = B;
    m.C = C;
    return m;
  }
  /// The smallest dictionary (z = q, optionally with a constant) of an nq × nu system.
  static KoopmanDictionary StateDictionary(int nq, int nu, bool constant) {
    KoopmanDictionary d;
    d.nq = nq;
    d.nu = nu;
    d.constant = constant;
    d.pressures = false;
    d.delays = 0;
    return d;
  }
  /// The model EDMD (ridge 0) fits on `steps` of this plant's data in StateDictionary.
  KoopmanModel Fitted(bool constant, int steps, std::uint64_t seed, double dt_s) const {
    const KoopmanDictionary d =
        StateDictionary(static_cast<int>(A.rows()), static_cast<int>(B.cols()), constant);
    return FitKoopman(d, Snapshots(d, steps, seed), 0.0, dt_s);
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

/// The file names (no directories) of a list of paths in a learned model's provenance
/// (`fit.logs`, `fit.validate`, `fit.selection.logs`).
inline std::set<std::string> ProvenanceFileNames(const YAML::Node& list) {
  std::set<std::string> out;
  for (const auto& n : list) out.insert(std::filesystem::path(n.as<std::string>()).filename());
  return out;
}

/// data/sopra's split of identification/README.md: the logs the learned models are fitted on,
/// and the held-out ones they are scored on.
inline std::set<std::string> SopraFitLogs() {
  return {"MPC_logger_4.csv", "MPC_logger_5.csv", "MPC_logger_hor72.csv",
          "MPC_logger_longtime1.csv", "MPC_logger_pos51.csv"};
}
inline std::set<std::string> SopraHeldOutLogs() {
  return {"MPC_logger_6.csv", "MPC_logger_fast2.csv", "MPC_logger_hor73.csv",
          "MPC_logger_longtime2.csv"};
}

}  // namespace softmpc::testing
