// The figure learned (reports/paper.h; issue 33): the physics MPC, the physics MPC with a learned
// residual, the Koopman MPC and quasi-static on the circle and the square, per plant, each learned
// model fitted on excitation runs of the plant it is evaluated on.
//
// Provenance. `softmpc excite` writes beside each log LOG.excitation.yaml (ExcitationRecord: the
// plant's name and type, the schedule's kind and seed). A learned model file records the logs it
// was fitted on (`residual.fit.logs`, `koopman.fit.logs`) and those it was scored on
// (`fit.validate`). LearnedFits reads, for every run of a controller with a learned model
// (options.model.residual or options.model.koopman), the model's fit logs and their records, and
// lists what breaks "fit and evaluation data are disjoint": a model without fit logs, a fit log
// that is missing or has no excitation record (not an excitation run), an excitation of another
// plant, an excitation seed that is one of the evaluation runs' seeds, a fit log that an
// evaluation run starts from (initial_log) or that the model was also scored on.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "reports/report.h"

namespace softmpc {

/// What made an excitation log (softmpc excite).
struct ExcitationRecord {
  std::string plant_name, plant, plant_config, arm, kind;
  long long seed = -1;
  double duration_s = 0, sample_time_s = 0;
};

/// The record's file beside a log: x.csv → x.excitation.yaml.
std::string ExcitationRecordFile(const std::string& log);
void WriteExcitationRecord(const ExcitationRecord& record, const std::string& log);
/// Throws std::runtime_error naming the file if it is missing or malformed.
ExcitationRecord ReadExcitationRecord(const std::string& file);

/// One learned model of one controller on one plant, with the data it was fitted on.
struct LearnedFit {
  std::string plant, controller;
  std::string kind;        ///< "residual" or "koopman"
  std::string model_file;
  std::vector<std::string> logs;              ///< fit.logs
  std::vector<ExcitationRecord> records;      ///< per log (default-constructed if none)
  std::vector<std::string> problems;          ///< why fit and evaluation data are not disjoint
};

/// Every (controller, plant) of the runs with a learned model, checked as described above.
std::vector<LearnedFit> LearnedFits(const std::vector<RunRecord>& runs);

/// CSV: plant, controller, kind, model, log, excitation plant, kind, seed, duration, problems.
std::string FormatLearnedFitsCsv(const std::vector<LearnedFit>& fits);

}  // namespace softmpc
