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
//   obstacle        the circle with one obstacle on its path: the penalised MPC (obstacle_mpc)
//                   and the soft MPC on the offline joint set (soft_mpc), the MPC without
//                   obstacle terms (pressure_mpc) and quasi-static. Claims per plant: each
//                   obstacle-aware MPC keeps the whole arm out of every sphere (CVODE: whole-arm
//                   clearance ≥ 0 at the logged q, worst seed; Bullet: no contact rows) and its
//                   path_ratio ≤ 1.15; the MPC without obstacle terms enters a sphere (else the
//                   figure shows nothing); soft_mpc is the more conservative: its RMSE away from
//                   the obstacles ≥ obstacle_mpc's.
//   two_obstacles   the circle with two sparse obstacles at 180° and 90° on it (the paper's
//                   (−0.14, 0) and (0, 0.14) m on its own circle). Claims likewise.
//   narrow_hole     (the paper's case for the soft MPC, not in its figures) the arm through a
//                   3 cm hole in a 1 cm plate at the middle connector, the tip on a 5 cm circle
//                   below: soft_mpc (joint set of Algorithm 1 on the plate), obstacle_mpc (the
//                   plate as a cover of penalised spheres, at the tip) and pressure_mpc. Claims
//                   per plant: soft_mpc keeps the arm out of the plate (CVODE: whole-arm
//                   clearance ≥ 0, worst seed; Bullet: no contact rows) and its RMSE ≤ 5 mm;
//                   pressure_mpc hits the plate.
//   robustness      (not in the paper) the circle and a smaller circle every case can reach, on
//                   CVODE (the arm file's valves) and Bullet, the plant differing from the controller's
//                   model (stiffness, actuation, masses, damping, valves, mocap noise, all at
//                   once) and the arm identified from the real logs. Controllers: robust_mpc and
//                   pressure_mpc (offset-free defaults), the same as *_paper (disturbance off),
//                   quasi_static. Claims per scenario and plant, for the offset-free MPCs: no MPC
//                   worse than quasi-static, path_ratio ≤ 1.1; where the plant can follow the
//                   reference statically below 90 % of p_max (controllers/reachability.h): the
//                   best MPC's RMSE ≤ 3 mm and ≤ ½ quasi-static's.
//   sim_to_real     (not in the paper) the lab's real closed-loop runs held out of the twin's
//                   fit (scenarios replay_mpc_*: each log's reference from where it began, at its
//                   rate), replayed by the paper's robust MPC as the lab's code ran it, on the
//                   twin over seeds and on the twin without its parts. Claims per log: the twin's
//                   median RMS and the median fast part of its error (its RMS between 1.2 and
//                   3 Hz, the real arm's 2 Hz swing) each within ±30 % of the real run's, and the
//                   real error inside the twin's seed spread at least half the time; the twin
//                   without its parts fails one of the first two (else they are too loose).
//                   Reported: real and replayed RMS and fast parts.
//   twin_damping    (not in the paper) the fit of the twin's damping part: the same replica
//                   replaying four fit logs (scenarios replay_fit_mpc_*) on the twin with its
//                   damping scaled over a grid, three seeds. Claim: the shipped twin's fast-part
//                   ratio replay / real, a geometric mean over the logs, is the grid's closest
//                   to 1.
//   twin            (not in the paper) every controller (robust_mpc, pressure_mpc, their paper
//                   formulations, the lab's MPC, quasi-static) on the twin, with the nominal
//                   model or the identified one, on the paper circle and the four held-out
//                   replays, three seeds. Claims per scenario and model: the paper's (each MPC's
//                   RMSE ≤ ½ quasi-static's) and every command inside its limits.
//   faults          the circle under injected sensor, estimator and valve faults: every fault
//                   counted and detected by the loop's checks, no detection no fault explains.
//
// The paper's open questions as sweeps (not in its figures; config/suites/sweep_*.yaml), each on
// CVODE with the arm file's valves and on Bullet, the solve time charged as the command's delay:
//   lap_time        circle RMSE against the lap period, the MPCs and quasi-static. Claim (the
//                   paper's "the quasi-static controller needs double the time of our MPC"), per
//                   MPC and plant: quasi-static at lap 2T tracks no better than the MPC at T,
//                   T = 10 s. Reported: the shortest lap period at which each controller's RMSE
//                   stays within 2 mm.
//   rate            circle RMSE against the control rate (10 … 100 Hz) at a fixed 0.5 s preview.
//                   Claim (the paper's "consistent improvement with frequency"), per MPC and
//                   plant: up to 50 Hz, no rate step raises the RMSE by more than 10 %.
//                   Reported: deadline misses per rate.
//   horizon         RMSE and p99 solve time against N (3 … 50) at 15 Hz. Claim, per MPC and
//                   plant: no deadline miss at any N (the solver keeps up with the period).
//   learned         (issue 33, not in the paper) the circle and the square: the physics MPC
//                   (robust_mpc), the same with a learned residual (residual_mpc), the Koopman
//                   MPC (koopman_mpc) and quasi-static, on CVODE with the nominal arm and with the
//                   arm identified from the real logs (each the controllers' model: matched), on
//                   Bullet (model the PCC arm) and on the twin of the real arm (model the
//                   identified arm); each learned model fitted on recorded excitation runs of
//                   that plant (reports/learned.h). Claims per scenario and plant: on the matched
//                   plants the residual MPC's RMSE <= 1.02 x the physics MPC's (the residual
//                   learns ~0), on the others <= the physics MPC's; per plant, the models' fit
//                   data are excitation runs of that plant, with seeds the evaluation does not
//                   use, none scored on or started from. Reported: RMSE, path ratio, p99 solve
//                   per controller; where the Koopman MPC tracks better and worse than the
//                   physics MPC; every fit's files and seeds.
//   underactuated   the circle with the arm of 2 PCC sections per segment (8 curvature
//                   coordinates, the same 6 chambers) as the plant, the MPC predicting with that
//                   model (scenario underactuated_circle) or with the one-section model
//                   (scenario circle, the plant's arm file in plant.options.mismatch). Claim
//                   (the paper's "MPC would also allow to control underactuated robots"), per
//                   MPC and plant: with the underactuated model, RMSE ≤ ½ quasi-static's.
//                   Reported: its RMSE against the one-section model's on the same plant.
#pragma once

#include <filesystem>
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

/// The figure whose suite file is named `suite_name` (a suite.json's "suite"), or nullptr.
const PaperFigure* PaperFigureOfSuite(const std::string& suite_name);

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
  double lap_period_s = 10;       ///< lap_time: T of "quasi-static at 2T vs the MPC at T"
  double lap_rmse_m = 0.002;      ///< lap_time: the RMSE whose lap period is reported
  double max_rate_hz = 50;        ///< rate: the claim holds up to this rate
  double rate_rmse_growth = 1.1;  ///< rate: largest RMSE ratio between consecutive rates
  std::string underactuated_scenario = "underactuated_circle";
  std::vector<std::string> obstacle_aware = {"obstacle_mpc", "soft_mpc"};
  std::string obstacle_free = "pressure_mpc";  ///< the same MPC without obstacle terms
  double obstacle_path_ratio = 1.15;
  double narrow_hole_rmse_m = 0.005;  ///< narrow_hole: soft_mpc's RMSE through the hole
  std::string one_section_scenario = "circle";
  std::string sim_to_real_plant = "twin";  ///< sim_to_real: the plant the claims are about
  double sim_to_real_tolerance = 0.3;      ///< its median RMS within ±this of the real run's
  double sim_to_real_inside = 0.5;         ///< the real error inside its seeds' spread this often
  /// …and the median fast part of its error (BandRms in this band) within ±tolerance of the
  /// real run's: the real arm's 2 Hz motion, which the RMS alone does not tell from a smooth run
  double sim_to_real_band_lo_hz = 1.2;
  double sim_to_real_band_hi_hz = 3.0;
  /// circle: the best MPC at this rate (names containing the MPC marker and ending in
  /// fast_suffix) tracks at least as well as each of lab_controllers (names starting with one,
  /// not ending in slow_suffix: at 50 Hz and at their own rates).
  std::string fast_suffix = "_50hz";
  std::string slow_suffix = "_15hz";
  std::vector<std::string> lab_controllers = {"osc", "inverse_dynamics"};
  /// learned: the physics MPC, the same with the learned residual, the Koopman MPC; on the
  /// matched plants (the plant is the controller's model) the residual MPC's RMSE within
  /// learned_matched_tolerance × the physics MPC's, elsewhere at most the physics MPC's.
  std::string learned_physics = "robust_mpc";
  std::string learned_residual = "residual_mpc";
  std::string learned_koopman = "koopman_mpc";
  std::vector<std::string> learned_matched_plants = {"cvode_nominal", "identified_arm"};
  double learned_matched_tolerance = 1.02;
};

/// Claims of one figure from its runs (means over seeds).
std::vector<ClaimCheck> CheckClaims(const std::string& figure, const std::vector<RunRecord>& runs,
                                    const ClaimOptions& options = {});

/// Markdown: one line per claim with PASS/FAIL and the numbers.
std::string FormatClaims(const std::vector<ClaimCheck>& claims);

/// A figure's own page in its directory, from its runs: the claims checked into summary.html
/// (beside the report's `notes`) and, with plots on, the figure's extra plots (sim_to_real's).
/// Returns the claims; `plot_problem` gets why extra plots were not written ("" if they were).
/// `softmpc paper` writes it after each figure's report, `softmpc report` on a figure directory.
std::vector<ClaimCheck> WriteFigurePage(const PaperFigure& figure, const std::filesystem::path& dir,
                                        const std::vector<RunRecord>& runs,
                                        const std::vector<std::string>& notes,
                                        const ReportOptions& options, std::string* plot_problem);

/// Markdown: the numbers a figure reports beside its claims (the sweeps' tables, the lap period
/// reaching an RMSE, the underactuated model against the one-section one); empty if none.
std::string FigureNumbers(const std::string& figure, const std::vector<RunRecord>& runs,
                          const ClaimOptions& options = {});

}  // namespace softmpc
