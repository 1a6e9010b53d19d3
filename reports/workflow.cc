#include "reports/workflow.h"

namespace softmpc {

namespace {

WorkflowResult RunAndReport(const nlohmann::json& manifest, const std::vector<RunSpec>& runs,
                            const std::filesystem::path& out, const WorkflowOptions& options,
                            const ComponentFactory& factory) {
  WorkflowResult result;
  // The report goes into the directory the runs went to, before it becomes `out`.
  result.summary = RunSuite(manifest, runs, factory, out, options.suite,
                            [&](const std::filesystem::path& dir, const SuiteRunSummary& s) {
                              if (options.report && options.suite.shard_count == 1 &&
                                  s.failed == 0) {
                                result.report = WriteReport(dir, options.report_options);
                                result.reported = true;
                              }
                            });
  return result;
}

}  // namespace

WorkflowResult RunSuiteFile(const std::string& suite_file, const std::filesystem::path& out,
                            const WorkflowOptions& options, const PathResolver& resolve,
                            const ComponentFactory& factory) {
  const SuiteSpec spec = LoadSuite(suite_file, resolve);
  const std::vector<RunSpec> runs = ExpandSuite(spec, resolve);
  return RunAndReport(SuiteManifest(spec.name, suite_file, runs), runs, out, options, factory);
}

WorkflowResult RunScenarioFile(const std::string& scenario_file, const std::filesystem::path& out,
                               const WorkflowOptions& options, const PathResolver& resolve,
                               const ComponentFactory& factory, const std::uint64_t* seed) {
  Scenario s = LoadScenario(scenario_file, resolve);
  if (seed) s.seed = *seed;
  const std::vector<RunSpec> runs = SingleRun(s);
  return RunAndReport(SuiteManifest(s.name, scenario_file, runs), runs, out, options, factory);
}

}  // namespace softmpc
