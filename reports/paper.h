// The paper's simulated figures as named experiments (config/suites/paper_<name>.yaml), and its
// claims checked as properties of our own runs.
//
//   circle          the MPC family vs quasi-static on the default circle (10 cm at z = −0.26 m),
//                   same rate and period. Claim: MPC RMSE ≤ ½ quasi-static RMSE, per MPC
//                   controller and plant.
//   square          the unreachable square (0.24 m side at z = −0.24 m). Claim: no corner is
//                   overshot: the tip never passes a corner along the incoming edge direction
//                   by more than 5 mm (metrics.h, corner_overshoot_m), per MPC controller and
//                   plant, worst seed.
//   obstacle        the circle with one obstacle on its path (penalised MPC vs robust MPC).
//                   Reported: clearance, hits, RMSE (no pass/fail claim in the paper).
//   two_obstacles   the circle with two sparse obstacles at 180° and 90° on it (the paper's
//                   (−0.14, 0) and (0, 0.14) m on its own circle). Reported likewise.
//   robustness      (not in the paper) the circle and a smaller circle every case can reach, on
//                   CVODE (fitted valves) and Bullet, the plant differing from the controller's
//                   model (stiffness, actuation, masses, damping, valves, mocap noise, all at
//                   once) and the arm identified from the real logs. Controllers: robust_mpc and
//                   pressure_mpc (offset-free defaults), the same as *_paper (disturbance off),
//                   quasi_static. Claims per scenario and plant, for the offset-free MPCs: no MPC
//                   worse than quasi-static, path_ratio ≤ 1.1; where the plant can follow the
//                   reference statically below 90 % of p_max (controllers/reachability.h): the
//                   best MPC's RMSE ≤ 3 mm and ≤ ½ quasi-static's.
#pragma once

#include <string>
#include <vector>

#include "reports/report.h"

namespace softmpc {

struct PaperFigure {
  std::string name;
  std::string suite;  ///< resource path of its suite file
  std::string description;
};

const std::vector<PaperFigure>& PaperFigures();

struct ClaimCheck {
  std::string figure, plant, claim;
  double value = 0, limit = 0;
  bool pass = false;
  bool applicable = true;  ///< false when a run the claim needs is missing
};

struct ClaimOptions {
  /// The claims are checked for every controller whose name contains this (the MPC family)…
  std::string mpc_marker = "mpc";
  std::string baseline = "quasi_static";  ///< …against this baseline
  double rmse_ratio = 0.5;
  double corner_overshoot_m = 0.005;
  double robust_rmse_m = 0.003;   ///< robustness: the best MPC's RMSE where reachable
  double max_path_ratio = 1.1;    ///< robustness: every MPC's tip path / reference path
};

/// Claims of one figure from its runs (means over seeds).
std::vector<ClaimCheck> CheckClaims(const std::string& figure, const std::vector<RunRecord>& runs,
                                    const ClaimOptions& options = {});

/// Markdown: one line per claim with PASS/FAIL and the numbers.
std::string FormatClaims(const std::vector<ClaimCheck>& claims);

}  // namespace softmpc
