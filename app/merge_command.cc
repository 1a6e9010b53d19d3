// `softmpc merge --out DIR SHARD_DIR...`: shard outputs of one suite → exactly the directory an
// unsharded run writes (then its report).
#include <fmt/core.h>

#include <memory>

#include "app/command_registry.h"
#include "experiments/suite_runner.h"
#include "reports/report.h"

namespace softmpc::app {
namespace {

struct MergeArgs {
  std::vector<std::string> shards;
  std::string out;
  bool force = false, no_report = false, no_plots = false;
};

CommandRegistrar registrar("merge", [](CLI::App& parent) {
  auto args = std::make_shared<MergeArgs>();
  CLI::App* cmd = parent.add_subcommand("merge", "Combine the shard directories of one suite");
  cmd->add_option("shards", args->shards, "Shard output directories")->required();
  cmd->add_option("--out,-o", args->out, "Merged output directory")->required();
  cmd->add_flag("--force", args->force, "Overwrite an existing output directory");
  cmd->add_flag("--no-report", args->no_report, "Do not write summary.csv/md and plots");
  cmd->add_flag("--no-plots", args->no_plots, "Skip the gnuplot plots");
  return CommandHandle{cmd, [args]() {
                         std::vector<std::filesystem::path> shards(args->shards.begin(),
                                                                   args->shards.end());
                         // The report is written into the merged directory before it
                         // replaces --out (one swap, runs and report together).
                         ReportResult r;
                         MergeShards(shards, args->out, args->force,
                                     [&](const std::filesystem::path& dir) {
                                       if (args->no_report) return;
                                       ReportOptions o;
                                       o.plots = !args->no_plots;
                                       r = WriteReport(dir, o);
                                     });
                         const std::vector<RunRecord> runs = LoadRuns(args->out);
                         if (!args->no_report) {
                           fmt::print("{}", FormatSummaryMarkdown(runs));
                           if (!r.plots_ok)
                             fmt::print(stderr, "softmpc: plots not written: {}\n", r.plot_problem);
                         }
                         int incomplete = 0;
                         for (const auto& run : runs) {
                           if (run.plant_problem.empty()) continue;
                           ++incomplete;
                           fmt::print(stderr, "softmpc: run {}: {}\n", run.id, run.plant_problem);
                         }
                         if (incomplete > 0) {
                           fmt::print(stderr, "softmpc: {} run(s) did not complete\n", incomplete);
                           return 3;
                         }
                         return 0;
                       }};
});

}  // namespace
}  // namespace softmpc::app
