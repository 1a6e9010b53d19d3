// `softmpc report DIR`: summary.csv, summary.md, plots and summary.html from the runs in DIR.
#include <fmt/core.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>

#include "app/command_registry.h"
#include "experiments/output.h"
#include "reports/paper.h"
#include "reports/report.h"

namespace softmpc::app {
namespace {

struct ReportArgs {
  std::string dir;
  bool no_plots = false;
  std::string gnuplot = "gnuplot";
};

// The paper figure whose suite wrote `dir` (its suite.json's "suite"), or nullptr.
const PaperFigure* FigureOf(const std::filesystem::path& dir) {
  std::ifstream in(dir / "suite.json");
  if (!in) return nullptr;
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object() || !j.contains("suite") || !j["suite"].is_string()) return nullptr;
  return PaperFigureOfSuite(j["suite"].get<std::string>());
}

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
                         o.plot.progress = [](const std::string& line) {
                           fmt::print(stderr, "softmpc: {}\n", line);
                         };
                         const ReportResult r = WriteReport(args->dir, o);
                         const std::vector<RunRecord> runs = LoadRuns(args->dir);
                         fmt::print("{}", FormatSummaryMarkdown(runs));
                         // A figure of `softmpc paper`: its page keeps its claims (and plots).
                         if (const PaperFigure* f = FigureOf(args->dir)) {
                           std::string why;
                           const std::vector<ClaimCheck> claims =
                               WriteFigurePage(*f, args->dir, runs, r.notes, o, &why);
                           fmt::print("\n### Claims of the figure {}\n\n{}", f->name,
                                      FormatClaims(claims));
                           if (!why.empty())
                             fmt::print(stderr, "softmpc: {} plots not written: {}\n", f->name, why);
                         }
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
