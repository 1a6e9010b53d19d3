// Per-run overrides of `softmpc run`, `suite` (and `paper`'s --duration): --set KEY=VALUE,
// --plant TYPE and --duration S change the scenario documents before they are validated, the
// way a suite's sweep `set:` does (experiments/scenario.h, ScenarioOverride), so the strict
// checks and the run directory's meta.json see the values the run used; errors about an
// overridden key name the option as the user wrote it.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "experiments/runner.h"
#include "experiments/scenario.h"
#include "reports/workflow.h"

namespace softmpc::app {

struct RunOverrideArgs {
  std::vector<std::string> set;  ///< KEY=VALUE, in the order given
  std::string plant;             ///< a plant type; empty: the scenario's (or the suite's) plants
  double duration_s = 0;
  CLI::Option* duration = nullptr;  ///< count() > 0: --duration was given
};

/// Adds --set (repeatable), --plant and --duration (the last one given counts) to `cmd`.
void AddRunOverrideOptions(CLI::App* cmd, RunOverrideArgs* args, bool with_set_and_plant = true);

/// The overrides in the order they apply: --plant (the whole `plant` section: the type, its
/// shipped options config/plants/<type>.yaml, the scenario's step_s), then every --set in order,
/// then --duration (duration_s).
std::vector<ScenarioOverride> MakeRunOverrides(const RunOverrideArgs& args);

/// The factory, its ConfigErrors about an overridden key naming the override.
ComponentFactory WithOverrideErrors(ComponentFactory factory,
                                    std::vector<ScenarioOverride> overrides);

/// The suite file with the overrides: --plant replaces the suite's `plants:` list (every run
/// on that plant), the rest applies to every run (SuiteSpec::run_overrides). Unless `quiet`, a
/// long expansion says how far it is on stderr.
std::vector<RunSpec> ExpandSuiteFile(const std::string& suite_file,
                                     const std::vector<ScenarioOverride>& overrides,
                                     std::string* suite_name, bool quiet = true);

/// More files of a reported output, written into `dir` (where the runs and the report went)
/// before it becomes `out`.
using ReportExtra = std::function<void(const std::filesystem::path& dir, const WorkflowResult&)>;

/// Runs `runs` into `out` (RunSuite, this shard), then reports unless sharded or failed (and
/// calls `extra`): what reports/workflow.h's RunSuiteFile does after loading. The report is
/// part of the output --force swaps in.
WorkflowResult RunAndReport(const std::string& name, const std::string& source,
                            const std::vector<RunSpec>& runs, const std::filesystem::path& out,
                            const WorkflowOptions& options, const ComponentFactory& factory,
                            const ReportExtra& extra = {});

}  // namespace softmpc::app
