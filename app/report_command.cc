// `softmpc report DIR`: summary.csv, summary.md, plots and summary.html from the runs in DIR.
#include <fmt/core.h>

#include <memory>
#include <optional>

#include "app/command_registry.h"
#include "experiments/output.h"
#include "reports/report.h"

namespace softmpc::app {
namespace {

struct ReportArgs {
  std::string dir;
  bool no_plots = false;
  std::string gnuplot = "gnuplot";
};

CommandRegistrar registrar("report", [](CLI::App& parent) {
  auto args = std::make_shared<ReportArgs>();
  CLI::App* cmd = parent.add_subcommand("report", "Tables and plots from a run or suite directory");
  cmd->add_option("dir", args->dir, "Output directory of softmpc run/suite/merge/paper (figure)")
      ->required();
  cmd->add_flag("--no-plots", args->no_plots, "Skip the gnuplot plots");
  cmd->add_option("--gnuplot", args->gnuplot, "gnuplot executable");
  return CommandHandle{cmd, [args]() {
                         ReportOptions o;
                         o.plots = !args->no_plots;
                         o.plot.gnuplot = args->gnuplot;
                         // One command at a time on an output (a suite still writing runs).
                         std::optional<OutputLock> lock;
                         if (IsSoftmpcOutput(args->dir)) lock.emplace(args->dir);
                         const ReportResult r = WriteReport(args->dir, o);
                         const std::vector<RunRecord> runs = LoadRuns(args->dir);
                         fmt::print("{}", FormatSummaryMarkdown(runs));
                         int incomplete = 0;
                         for (const auto& run : runs) {
                           if (run.plant_problem.empty()) continue;
                           ++incomplete;
                           fmt::print(stderr, "softmpc: run {} did not complete: {}\n", run.id,
                                      run.plant_problem);
                         }
                         const std::string plots =
                             o.plots && r.plots_ok ? fmt::format(", {}/plots/", args->dir) : "";
                         fmt::print("\n{} runs: wrote {}/summary.csv, {}/summary.md, {}/summary.html{}\n",
                                    r.runs, args->dir, args->dir, args->dir, plots);
                         for (const auto& note : r.notes) fmt::print(stderr, "softmpc: {}\n", note);
                         if (!r.plots_ok) {
                           fmt::print(stderr, "softmpc: plots not written: {}\n", r.plot_problem);
                           return 1;
                         }
                         // As run / suite / merge: everything written, but not every run whole.
                         return incomplete > 0 ? 3 : 0;
                       }};
});

}  // namespace
}  // namespace softmpc::app
