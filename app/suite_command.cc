// `softmpc suite SUITE --out DIR [--jobs N] [--shard k/n] [--resume|--force] [--quiet]
// [--set KEY=VALUE]... [--plant TYPE] [--duration S]`: scenarios × controllers × plants × seeds,
// in parallel and/or as one deterministic shard, optionally with per-run overrides.
#include <fmt/core.h>

#include <memory>

#include "app/cli_checks.h"
#include "app/command_registry.h"
#include "app/interrupt.h"
#include "app/run_overrides.h"
#include "app/work_limits_option.h"
#include "experiments/components.h"
#include "reports/workflow.h"

namespace softmpc::app {
namespace {

struct SuiteArgs {
  std::string suite, out, shard = "1/1";
  int jobs = 1;
  bool allow_large = false;
  bool force = false, resume = false, quiet = false, no_report = false, no_plots = false;
  RunOverrideArgs overrides;
};

CommandRegistrar registrar("suite", [](CLI::App& parent) {
  auto args = std::make_shared<SuiteArgs>();
  CLI::App* cmd =
      parent.add_subcommand("suite", "Run a suite of scenarios x controllers x plants x seeds");
  cmd->add_option("suite", args->suite, "Suite YAML (e.g. config/suites/paper_circle.yaml)")
      ->required();
  cmd->add_option("--out,-o", args->out, "Output directory")->required();
  cmd->add_option("--jobs,-j", args->jobs, "Runs in parallel on this machine")
      ->check(IntegerIn(1));
  cmd->add_option("--shard", args->shard,
                  "Run only shard k of n (k/n, 1-based), e.g. $SLURM_ARRAY_TASK_ID/8");
  AddRunOverrideOptions(cmd, &args->overrides);
  auto* force = cmd->add_flag("--force", args->force, "Overwrite an existing output directory");
  cmd->add_flag("--resume", args->resume, "Continue an interrupted suite, skipping finished runs")
      ->excludes(force);
  cmd->add_flag("--quiet,-q", args->quiet, "No progress on stderr");
  AddAllowLargeFlag(cmd, &args->allow_large);
  cmd->add_flag("--no-report", args->no_report, "Do not write summary.csv/md and plots");
  cmd->add_flag("--no-plots", args->no_plots, "Skip the gnuplot plots");
  return CommandHandle{
      cmd, [args]() {
        const CliInterrupt interrupt;  // Ctrl-C stops the runs, keeps the finished ones
        WorkflowOptions o = CommonWorkflowOptions(args->quiet, args->allow_large, args->force,
                                                  args->resume, args->no_plots);
        o.suite.jobs = args->jobs;
        try {
          ParseShard(args->shard, &o.suite.shard_index, &o.suite.shard_count);
        } catch (const std::invalid_argument& e) {
          throw UsageError(e.what());
        }
        o.report = !args->no_report;
        const std::vector<ScenarioOverride> overrides = MakeRunOverrides(args->overrides);
        const std::string file = ResolveResource(args->suite);
        std::string name;
        const std::vector<RunSpec> runs = ExpandSuiteFile(file, overrides, &name, args->quiet);
        const WorkflowResult r =
            RunAndReport(name, file, runs, args->out, o,
                         WithOverrideErrors(DefaultComponentFactory(), overrides));
        if (!args->quiet) {
          fmt::print(stderr,
                     "softmpc: {} runs in this shard: {} run, {} already finished, {} failed\n",
                     r.summary.total, r.summary.completed, r.summary.skipped, r.summary.failed);
        }
        if (r.reported) {
          fmt::print("{}", FormatSummaryMarkdown(LoadRuns(args->out)));
          if (!r.report.plots_ok)
            fmt::print(stderr, "softmpc: plots not written: {}\n", r.report.plot_problem);
        } else if (o.suite.shard_count > 1 && !args->quiet) {
          fmt::print(stderr, "softmpc: shard {} written; combine the shards with `softmpc merge`\n",
                     args->shard);
        }
        if (r.summary.plant_failures > 0) {
          for (const auto& why : r.summary.plant_failure_runs)
            fmt::print(stderr, "softmpc: run {}\n", why);
          fmt::print(stderr,
                     "softmpc: {} run(s) did not complete (plant failure or early end); see "
                     "summary.md\n",
                     r.summary.plant_failures);
        }
        if (r.summary.failed > 0) return 1;
        return r.summary.plant_failures > 0 ? 3 : 0;
      }};
});

}  // namespace
}  // namespace softmpc::app
