// summary.html: the report as one page that opens from the disk (no server, no network): the
// tables and notes of summary.md, the claims (paper figures), and per scenario × plant its plots
// and the arm's still strip, as relative links to files under the report directory (each link
// is written only if its file exists).
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "reports/report.h"

namespace softmpc {

/// &, <, >, " and ' as entities.
std::string HtmlEscape(const std::string& text);

/// The Markdown softmpc writes (headings, paragraphs, "- " lists, pipe tables, **bold**,
/// `code`) as HTML. `after_heading(text)` is called with each heading's text and its result is
/// put at the end of that heading's section (before the next heading of any level).
std::string MarkdownToHtml(const std::string& markdown,
                           const std::function<std::string(const std::string&)>& after_heading = {});

/// A whole page: doctype, head (charset, title, an inline style sheet), body.
std::string HtmlPage(const std::string& title, const std::string& body);

/// The figures of one scenario × plant group whose files exist under dir/plots, as HTML with
/// links relative to dir joined to `prefix` ("" or "figure/").
std::string GroupFiguresHtml(const std::filesystem::path& dir, const std::string& prefix,
                             const std::string& scenario, const std::string& plant);

/// Writes dir/summary.html from the runs (FormatSummaryMarkdown), the claims (Markdown, may be
/// empty) and the notes (pictures left out).
void WriteSummaryHtml(const std::filesystem::path& dir, const std::vector<RunRecord>& runs,
                      const std::string& claims_markdown, const std::vector<std::string>& notes);

/// One figure's section of paper.html (written in `out`, the figure's runs in out/<figure>/): a
/// link to the figure's summary.html, its tables with each group's figures, and its claims.
std::string PaperFigureHtml(const std::filesystem::path& out, const std::string& figure,
                            const std::string& description, const std::vector<RunRecord>& runs,
                            const std::string& claims_markdown);

}  // namespace softmpc
