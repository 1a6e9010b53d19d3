// What the commands do, as library calls (so tests drive them with fake components):
// scenario or suite file → validated runs → output directory → report.
#pragma once

#include <filesystem>
#include <string>

#include "experiments/suite_runner.h"
#include "reports/report.h"

namespace softmpc {

struct WorkflowOptions {
  SuiteRunOptions suite;
  bool report = true;  ///< write summary.csv/md and plots when every run of the suite is there
  ReportOptions report_options;
};

struct WorkflowResult {
  SuiteRunSummary summary;
  bool reported = false;
  ReportResult report;
};

/// Loads and validates the suite (ConfigError before any output), runs it (this shard) into
/// out, then reports unless sharded.
WorkflowResult RunSuiteFile(const std::string& suite_file, const std::filesystem::path& out,
                            const WorkflowOptions& options, const PathResolver& resolve,
                            const ComponentFactory& factory);

/// One scenario as a one-run suite (optionally with another seed).
WorkflowResult RunScenarioFile(const std::string& scenario_file, const std::filesystem::path& out,
                               const WorkflowOptions& options, const PathResolver& resolve,
                               const ComponentFactory& factory,
                               const std::uint64_t* seed = nullptr);

}  // namespace softmpc
