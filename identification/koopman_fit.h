// EDMD fit of the lifted linear model (model/koopman_model.h) from logs, and its open-loop
// prediction error (issue 33).
//
// The logs are resampled onto the model's period dt per contiguous piece (max_gap_s): q and the
// measured chamber pressures (ActualChamberPressures: the logged ones, else the arm's valve model
// on the commands) linearly interpolated, the commanded ones held (row k's command acts over
// [t_k, t_k+1), the log convention). Snapshots (z_k, u_k, z_{k+1}) of every grid step with its d
// delays inside the piece; the tip of the snapshot is the --arm's forward kinematics of q_k.
// EDMD: the rows of [A B] that are not exact shifts (q, pressures, features) minimise
//   Σ_k ‖z_{k+1} − A z_k − B u_k‖² + λ N ‖[A B] S‖²
// (S: the regressors' std over the snapshots; the constant column unpenalised) and C minimises
// Σ_k ‖tip_k − C z_k‖² + λ N ‖C S_z‖²: linear least squares (LDLT of the normal equations).
// With λ = 0 and the data of a linear system whose state is in the dictionary, A and B are
// recovered to rounding.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "identification/log.h"
#include "model/arm_model.h"
#include "model/koopman_model.h"

namespace YAML {
class Node;
}

namespace softmpc {

struct KoopmanFitOptions {
  double dt_s = 1.0 / 15.0;      ///< the model's period (the MPC's)
  bool constant = true;
  bool pressures = true;
  int delays = 1;
  std::string features = "rbf";  ///< none | polynomial | rbf
  int degree = 2;                ///< polynomial: monomials of degree 2..degree of scaled q
  int rbf_centres = 20;          ///< rbf: centres drawn from the fit snapshots' scaled q
  double rbf_width = 1.0;        ///< rbf: in scaled q
  std::uint64_t seed = 1;        ///< rbf: the draw of the centres
  double ridge = 1e-6;           ///< λ (relative: λ N on the scaled regressors)
  double max_gap_s = 0.2;        ///< longer sample intervals split a log
  bool IsValid(std::string* why) const;
};

struct KoopmanCandidate {
  std::string label;  ///< DescribeKoopmanOptions
  KoopmanFitOptions options;
};

/// How `identify --fit koopman` chooses its dictionary and ridge (`selection:` of
/// config/identification/koopman.yaml), as the residual's (identification/residual_fit.h):
/// none: the `koopman_fit:` options as they are. cv: leave-one-log-out over the fit logs only:
/// each candidate (the `koopman_fit:` options with the dictionary and ridge keys it sets
/// changed; the period and gaps are the base's) is fitted on all fit logs but one and scored by
/// the open-loop prediction RMSE of q on the one left out at horizon_s (windows every stride_s,
/// KoopmanMultiStepError), pooled over the folds (RMS over every predicted sample); a candidate
/// a fold cannot fit (too few snapshots) or whose score is not finite is not eligible; the
/// eligible one with the lowest pooled RMSE is chosen and refitted on all fit logs.
struct KoopmanSelectionOptions {
  std::string method = "none";  ///< none | cv
  double horizon_s = 0.5;
  double stride_s = 0.25;
  std::vector<KoopmanCandidate> candidates;  ///< cv: at least one
  bool IsValid(std::string* why) const;
};

/// Reads `koopman_fit:` (config/identification/koopman.yaml) strictly over `o`, and its
/// `selection:` (candidates over the `koopman_fit:` options read) into `selection` if not null
/// (read and checked either way).
void LoadKoopmanFitOptions(const YAML::Node& node, const std::string& source,
                           KoopmanFitOptions* o, KoopmanSelectionOptions* selection = nullptr);

/// One line naming the options that shape the model (a candidate's label).
std::string DescribeKoopmanOptions(const KoopmanFitOptions& o);

/// Snapshots as columns: Z (nz × N), U (nu × N), Zn (nz × N: z_{k+1}), tip (3 × N).
struct KoopmanSnapshots {
  Eigen::MatrixXd Z, U, Zn, tip;
  int size() const { return static_cast<int>(Z.cols()); }
};

/// A log on the model's grid (above): time, q (n × nq), measured pseudo-pressures (n × nu) and
/// command pseudo-pressures (n × nu) of one contiguous piece.
struct KoopmanTrack {
  Eigen::VectorXd time;
  Eigen::MatrixXd q, pressure, command;
};
std::vector<KoopmanTrack> ResampleLog(const ArmModel& arm, const TimeSeriesLog& log, double dt_s,
                                      double max_gap_s);

/// The dictionary of `options` for an arm of nq, nu, its feature scaling and RBF centres from
/// the q samples (rows) it is fitted on.
KoopmanDictionary MakeKoopmanDictionary(int nq, int nu, const KoopmanFitOptions& options,
                                        const Eigen::MatrixXd& q_samples);

/// The snapshots of the tracks under `dictionary`; tip by the arm's forward kinematics.
KoopmanSnapshots MakeSnapshots(const ArmModel& arm, const KoopmanDictionary& dictionary,
                               const std::vector<KoopmanTrack>& tracks);

/// EDMD (above). Throws std::invalid_argument with fewer snapshots than regressors or
/// non-finite data.
KoopmanModel FitKoopman(const KoopmanDictionary& dictionary, const KoopmanSnapshots& snapshots,
                        double ridge, double dt_s);

/// The whole fit from logs: resample, dictionary, snapshots, EDMD.
KoopmanModel FitKoopmanToLogs(const ArmModel& arm, const std::vector<TimeSeriesLog>& logs,
                              const KoopmanFitOptions& options);

struct KoopmanPredictionError {
  double rmse_rad = 0;  ///< RMS over every predicted grid sample and coordinate of q
  int windows = 0, samples = 0;
};

/// Open-loop prediction error of q on the logs' grid: windows every stride_s (from the grid step
/// with its delays inside the piece), lifted from the logged history, rolled forward with the
/// logged commands over horizon_s, compared with the resampled logged q.
KoopmanPredictionError KoopmanMultiStepError(const ArmModel& arm, const KoopmanModel& model,
                                             const std::vector<TimeSeriesLog>& logs,
                                             double horizon_s, double stride_s, double max_gap_s);

struct KoopmanCandidateScore {
  std::string label;
  double rmse_rad = 0;  ///< pooled over the folds
  int windows = 0;
  bool eligible = false;
  std::string failure;  ///< why a fold could not fit or score it ("" if it could)
};

struct KoopmanSelection {
  int chosen = -1;  ///< index into the candidates (-1: none eligible)
  std::vector<KoopmanCandidateScore> scores;
  std::vector<std::string> logs;  ///< the sources of every log the selection read
};

/// Leave-one-log-out selection (KoopmanSelectionOptions) over `logs` (at least 2; the only data
/// it reads). Throws std::invalid_argument with fewer than 2 logs or no candidate.
KoopmanSelection SelectKoopmanOptions(const ArmModel& arm, const std::vector<TimeSeriesLog>& logs,
                                      const KoopmanSelectionOptions& selection,
                                      const std::function<void(const std::string&)>& progress = {});

}  // namespace softmpc
