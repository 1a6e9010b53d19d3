// `softmpc run SCENARIO --out DIR [--set KEY=VALUE]... [--plant TYPE] [--duration S]`: one
// closed-loop run (a one-run suite), its log, metadata, metrics, summary table and plots.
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

struct RunArgs {
  std::string scenario, out;
  bool allow_large = false;
  bool force = false, resume = false, quiet = false, no_plots = false;
  std::int64_t seed = -1;
  RunOverrideArgs overrides;
};

CommandRegistrar registrar("run", [](CLI::App& parent) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* cmd = parent.add_subcommand("run", "Run one scenario (closed loop) and report it");
  cmd->add_option("scenario", args->scenario, "Scenario YAML (e.g. config/scenarios/circle.yaml)")
      ->required();
  cmd->add_option("--out,-o", args->out,
                  "Output directory (must not exist unless --force or --resume)")
      ->required();
  cmd->add_option("--seed", args->seed, "Override the scenario's seed (default: the scenario's)")
      ->check(IntegerIn(0))
      ->default_str("");
  AddRunOverrideOptions(cmd, &args->overrides);
  auto* force = cmd->add_flag("--force", args->force, "Overwrite an existing output directory");
  cmd->add_flag("--resume", args->resume,
                "Keep the run of an existing output directory if it finished with the same "
                "scenario (then only report it), else run it")
      ->excludes(force);
  cmd->add_flag("--quiet,-q", args->quiet, "No progress on stderr");
  AddAllowLargeFlag(cmd, &args->allow_large);
  cmd->add_flag("--no-plots", args->no_plots, "Skip the gnuplot plots");
  return CommandHandle{
      cmd, [args]() {
        const CliInterrupt interrupt;  // Ctrl-C stops the runs, keeps the finished ones
        WorkflowOptions o = CommonWorkflowOptions(args->quiet, args->allow_large, args->force,
                                                  args->resume, args->no_plots);
        o.suite.single_run = true;
        const std::vector<ScenarioOverride> overrides = MakeRunOverrides(args->overrides);
        const std::string file = ResolveResource(args->scenario);
        Scenario s = LoadScenario(file, ResolveResource, overrides);
        if (args->seed >= 0) s.seed = static_cast<std::uint64_t>(args->seed);
        const WorkflowResult r =
            RunAndReport(s.name, file, SingleRun(s), args->out, o,
                         WithOverrideErrors(DefaultComponentFactory(), overrides));
        if (r.summary.failed > 0) return 1;
        if (r.summary.skipped > 0 && !args->quiet)
          fmt::print(stderr, "softmpc: the run in {} had finished (--resume); reported it again\n",
                     args->out);
        fmt::print("{}", FormatSummaryMarkdown(LoadRuns(args->out)));
        fmt::print("\nwrote {}/runs/, summary.csv, summary.md, summary.html{}\n", args->out,
                   args->no_plots ? "" : ", plots/");
        if (!r.report.plots_ok)
          fmt::print(stderr, "softmpc: plots not written: {}\n", r.report.plot_problem);
        if (r.summary.plant_failures > 0) {
          fmt::print(stderr, "softmpc: the run did not complete (see summary.md); exit status 3\n");
          return 3;
        }
        return 0;
      }};
});

}  // namespace
}  // namespace softmpc::app
