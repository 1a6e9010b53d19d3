// `softmpc paper --out DIR [--only circle,...]`: the paper's simulated figures (reports/paper.h),
// each a suite run into DIR/<figure>/ with its summary and plots, then DIR/paper.md (tables and
// the paper's claims checked on our runs) and DIR/paper_summary.csv (every run, with a figure
// column), DIR/paper.html (the same with every figure's plots and arm strips) and each
// figure's summary.html with its claims. Prints each figure's comparison table and claims.
#include <fmt/core.h>

#include <map>
#include <memory>
#include <set>
#include <sstream>

#include "app/cli_checks.h"
#include "app/command_registry.h"
#include "app/interrupt.h"
#include "app/run_overrides.h"
#include "app/work_limits_option.h"
#include "experiments/components.h"
#include "experiments/output.h"
#include "reports/html.h"
#include "reports/paper.h"
#include "reports/sim_to_real.h"
#include "reports/workflow.h"

namespace softmpc::app {
namespace {

struct PaperArgs {
  std::string out, only;
  int jobs = 1;
  bool force = false, resume = false, quiet = false, no_plots = false, check = false;
  bool allow_large = false;
  RunOverrideArgs overrides;  ///< --duration only
};

std::vector<PaperFigure> Selected(const std::string& only, bool given) {
  if (!given) return PaperFigures();
  if (only.empty()) throw UsageError("--only: no figure named (omit --only for all)");
  std::vector<PaperFigure> out;
  std::stringstream ss(only);
  std::string name;
  std::set<std::string> seen;
  while (std::getline(ss, name, ',')) {
    const auto& all = PaperFigures();
    if (name.empty())
      throw UsageError(fmt::format("--only '{}': empty figure name", only));
    auto it =
        std::find_if(all.begin(), all.end(), [&](const PaperFigure& f) { return f.name == name; });
    if (it == all.end()) {
      std::string list;
      for (const auto& f : all) list += (list.empty() ? "" : ", ") + f.name;
      throw UsageError(
          fmt::format("--only: unknown figure '{}' (figures: {})", name, list));
    }
    if (seen.insert(name).second) out.push_back(*it);
  }
  if (out.empty()) throw UsageError("--only: no figure named (omit --only for all)");
  return out;
}

CommandRegistrar registrar("paper", [](CLI::App& parent) {
  auto args = std::make_shared<PaperArgs>();
  CLI::App* cmd = parent.add_subcommand(
      "paper", "Reproduce the paper's simulated figures (CSV, tables, plots)");
  cmd->add_option("--out,-o", args->out, "Output directory (one subdirectory per figure)")
      ->required();
  std::string figure_names;
  for (const auto& f : PaperFigures()) figure_names += (figure_names.empty() ? "" : ", ") + f.name;
  auto* only = cmd->add_option("--only", args->only, "Comma-separated figures: " + figure_names);
  cmd->add_option("--jobs,-j", args->jobs, "Runs in parallel")->check(IntegerIn(1));
  auto* force = cmd->add_flag("--force", args->force, "Overwrite existing figure directories");
  cmd->add_flag("--resume", args->resume, "Continue interrupted figures")->excludes(force);
  cmd->add_flag("--quiet,-q", args->quiet, "No progress on stderr");
  cmd->add_flag("--no-plots", args->no_plots, "Skip the gnuplot plots");
  cmd->add_flag("--check", args->check, "Exit with status 3 if a claim of the paper fails");
  AddAllowLargeFlag(cmd, &args->allow_large);
  AddRunOverrideOptions(cmd, &args->overrides, /*with_set_and_plant=*/false);
  return CommandHandle{
      cmd, [args, only]() {
        const CliInterrupt interrupt;  // Ctrl-C stops the runs, keeps the finished ones
        const std::vector<PaperFigure> figures = Selected(args->only, only->count() > 0);
        WorkflowOptions o = CommonWorkflowOptions(args->quiet, args->allow_large, args->force,
                                                  args->resume, args->no_plots);
        o.suite.jobs = args->jobs;
        const std::filesystem::path out = args->out;
        // --duration: a quick look at every figure (the claims are about full-length runs).
        const std::vector<ScenarioOverride> overrides = MakeRunOverrides(args->overrides);
        const ComponentFactory factory = WithOverrideErrors(DefaultComponentFactory(), overrides);
        // Validate every figure's suite before running any.
        std::vector<std::vector<RunSpec>> figure_runs;
        std::vector<std::string> figure_suite_names;
        for (const auto& f : figures) {
          figure_suite_names.emplace_back();
          figure_runs.push_back(
              ExpandSuiteFile(ResolveResource(f.suite), overrides, &figure_suite_names.back()));
        }

        const bool shortened = args->overrides.duration && args->overrides.duration->count() > 0;
        const std::string shortened_note =
            shortened ? fmt::format(
                            "**Runs shortened to {:g} s (--duration)**: the claims are about "
                            "full-length runs; their PASS/FAIL below does not test them.\n",
                            args->overrides.duration_s)
                      : "";
        std::string md = "# The paper's simulated figures, reproduced\n\n";
        md +=
            fmt::format("softmpc {}; runs, summaries and plots per figure in the subdirectories.\n",
                        GitRevision());
        if (shortened) md += "\n" + shortened_note;
        // Each figure's part of paper.md, paper.html and paper_summary.csv, by figure name; put
        // together in the figures' order, so a figure run alone (--only) leaves the others'
        // parts in place from their directories.
        struct Section {
          std::string md, html, csv;
        };
        std::map<std::string, Section> sections;
        std::string csv_header;
        bool all_pass = true, failed_runs = false;
        int incomplete_runs = 0;
        auto add_section = [&](const PaperFigure& f, const std::vector<RunRecord>& runs,
                               const std::vector<ClaimCheck>& claims, const std::string& origin) {
          for (const auto& c : claims) all_pass = all_pass && (c.pass || !c.applicable);
          Section sec;
          sec.html = PaperFigureHtml(out, f.name, f.description, runs, FormatClaims(claims));
          std::string table = FormatSummaryMarkdown(runs);
          table = table.substr(table.find("\n## "));  // drop the document title
          const std::string numbers = FigureNumbers(f.name, runs);
          sec.md = fmt::format("\n# Figure: {} ({})\n{}{}\n### Claims\n\n{}{}", f.name,
                               f.description, origin, table, FormatClaims(claims),
                               numbers.empty() ? "" : "\n### Numbers\n" + numbers);
          const std::string summary = FormatSummaryCsv(runs);
          const auto first_newline = summary.find('\n');
          if (csv_header.empty()) csv_header = "figure," + summary.substr(0, first_newline + 1);
          std::stringstream lines(summary.substr(first_newline + 1));
          std::string line;
          while (std::getline(lines, line)) sec.csv += f.name + "," + line + "\n";
          sections[f.name] = sec;
          return sec.md;
        };
        for (std::size_t fi = 0; fi < figures.size(); ++fi) {
          const PaperFigure& f = figures[fi];
          if (!args->quiet) fmt::print(stderr, "softmpc: figure {}: {}\n", f.name, f.description);
          // The figure's page with its claims and its extra plots go into the figure's directory
          // before it becomes out/<figure> (with --force, swapped in complete).
          std::vector<RunRecord> runs;
          std::vector<ClaimCheck> claims;
          const WorkflowResult r = RunAndReport(
              figure_suite_names[fi], ResolveResource(f.suite), figure_runs[fi], out / f.name, o,
              factory, [&](const std::filesystem::path& dir, const WorkflowResult& wr) {
                runs = LoadRuns(dir);
                std::string why;
                claims = WriteFigurePage(f, dir, runs, wr.report.notes, o.report_options, &why);
                if (!why.empty())
                  fmt::print(stderr, "softmpc: {} plots not written: {}\n", f.name, why);
              });
          if (r.summary.failed > 0) {
            failed_runs = true;
            continue;
          }
          for (const auto& why : r.summary.plant_failure_runs) {
            ++incomplete_runs;
            fmt::print(stderr, "softmpc: figure {}: run {}\n", f.name, why);
          }
          fmt::print("{}", add_section(f, runs, claims, ""));
          if (!r.report.plots_ok)
            fmt::print(stderr, "softmpc: plots not written: {}\n", r.report.plot_problem);
        }
        // Figures not run now whose directories an earlier `softmpc paper` left in `out`.
        for (const PaperFigure& f : PaperFigures()) {
          if (sections.count(f.name) || !std::filesystem::exists(out / f.name / "suite.json"))
            continue;
          try {
            const std::vector<RunRecord> runs = LoadRuns(out / f.name);
            if (runs.empty()) continue;
            add_section(f, runs, CheckClaims(f.name, runs),
                        fmt::format("\nNot run by this command: the runs of an earlier one, "
                                    "read from {}/.\n",
                                    f.name));
          } catch (const std::exception& e) {
            fmt::print(stderr, "softmpc: figure {} left out of paper.md: {}\n", f.name, e.what());
          }
        }
        std::string csv, html_sections;
        for (const PaperFigure& f : PaperFigures()) {
          const auto it = sections.find(f.name);
          if (it == sections.end()) continue;
          md += it->second.md;
          html_sections += it->second.html;
          csv += it->second.csv;
        }
        if (!csv.empty()) csv = csv_header + csv;
        if (shortened) fmt::print("\n{}", shortened_note);
        std::filesystem::create_directories(out);
        WriteFileAtomic(out / "paper.md", md);
        WriteFileAtomic(out / "paper.html",
                        HtmlPage("The paper's simulated figures, reproduced",
                                 fmt::format("<h1>The paper's simulated figures, reproduced</h1>\n"
                                             "<p>softmpc {}.</p>\n{}{}",
                                             HtmlEscape(GitRevision()),
                                             shortened ? "<p><strong>Runs shortened (--duration): "
                                                         "the claims are about full-length runs; "
                                                         "their PASS/FAIL does not test them."
                                                         "</strong></p>\n"
                                                       : "",
                                             html_sections)));
        if (!csv.empty()) WriteFileAtomic(out / "paper_summary.csv", csv);
        fmt::print("\nwrote {}/paper.md, {}/paper_summary.csv and one directory per figure\n",
                   args->out, args->out);
        if (failed_runs) return 1;
        if (incomplete_runs > 0) {
          fmt::print(stderr,
                     "softmpc: {} run(s) did not complete (plant failure); see the "
                     "figures' summary.md\n",
                     incomplete_runs);
          return 1;
        }
        return args->check && !all_pass ? 3 : 0;
      }};
});

}  // namespace
}  // namespace softmpc::app
