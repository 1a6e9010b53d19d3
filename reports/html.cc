#include "reports/html.h"

#include <fmt/core.h>

#include <algorithm>
#include <sstream>

#include "experiments/output.h"

namespace softmpc {

namespace fs = std::filesystem;

std::string HtmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

namespace {

// Inline Markdown: **bold** and `code`, the rest escaped. An unpaired marker stays literal.
std::string Inline(const std::string& text) {
  std::string out;
  std::size_t i = 0;
  while (i < text.size()) {
    if (text.compare(i, 2, "**") == 0) {
      const std::size_t end = text.find("**", i + 2);
      if (end != std::string::npos) {
        out += "<strong>" + Inline(text.substr(i + 2, end - i - 2)) + "</strong>";
        i = end + 2;
        continue;
      }
    }
    if (text[i] == '`') {
      const std::size_t end = text.find('`', i + 1);
      if (end != std::string::npos) {
        out += "<code>" + HtmlEscape(text.substr(i + 1, end - i - 1)) + "</code>";
        i = end + 1;
        continue;
      }
    }
    out += HtmlEscape(std::string(1, text[i]));
    ++i;
  }
  return out;
}

std::vector<std::string> Cells(const std::string& line) {
  std::vector<std::string> cells;
  std::string s = line;
  if (!s.empty() && s.front() == '|') s.erase(0, 1);
  if (!s.empty() && s.back() == '|') s.pop_back();
  std::stringstream ss(s);
  std::string cell;
  while (std::getline(ss, cell, '|')) {
    const auto b = cell.find_first_not_of(' ');
    const auto e = cell.find_last_not_of(' ');
    cells.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  return cells;
}

}  // namespace

std::string MarkdownToHtml(const std::string& markdown,
                           const std::function<std::string(const std::string&)>& after_heading) {
  std::vector<std::string> lines;
  {
    std::stringstream ss(markdown);
    std::string l;
    while (std::getline(ss, l)) lines.push_back(l);
  }
  std::string out, heading;
  std::string paragraph;
  bool in_list = false;
  auto flush = [&]() {
    if (!paragraph.empty()) out += "<p>" + Inline(paragraph) + "</p>\n";
    paragraph.clear();
    if (in_list) out += "</ul>\n";
    in_list = false;
  };
  auto end_section = [&]() {
    flush();
    if (!heading.empty() && after_heading) out += after_heading(heading);
  };
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string& l = lines[i];
    if (l.empty()) {
      flush();
    } else if (l[0] == '#') {
      end_section();
      std::size_t level = l.find_first_not_of('#');
      heading = l.substr(std::min(level + 1, l.size()));
      level = std::min<std::size_t>(level, 6);
      out += fmt::format("<h{}>{}</h{}>\n", level, Inline(heading), level);
    } else if (l.rfind("- ", 0) == 0) {
      if (!paragraph.empty()) {
        out += "<p>" + Inline(paragraph) + "</p>\n";
        paragraph.clear();
      }
      if (!in_list) out += "<ul>\n";
      in_list = true;
      out += "<li>" + Inline(l.substr(2)) + "</li>\n";
    } else if (l[0] == '|') {
      flush();
      out += "<table>\n";
      const auto head = Cells(l);
      out += "<thead><tr>";
      for (const auto& c : head) out += "<th>" + Inline(c) + "</th>";
      out += "</tr></thead>\n<tbody>\n";
      if (i + 1 < lines.size() && lines[i + 1].rfind("|-", 0) == 0) ++i;  // the rule line
      while (i + 1 < lines.size() && !lines[i + 1].empty() && lines[i + 1][0] == '|') {
        ++i;
        const auto cells = Cells(lines[i]);
        out += "<tr>";
        for (std::size_t k = 0; k < cells.size(); ++k)
          out += fmt::format("<{0}>{1}</{0}>", k == 0 ? "th" : "td", Inline(cells[k]));
        out += "</tr>\n";
      }
      out += "</tbody>\n</table>\n";
    } else {
      if (in_list) flush();
      paragraph += (paragraph.empty() ? "" : " ") + l;
    }
  }
  end_section();
  return out;
}

std::string HtmlPage(const std::string& title, const std::string& body) {
  return fmt::format(
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n"
      "<style>\n"
      "body {{ font-family: sans-serif; max-width: 1400px; margin: 1em auto; padding: 0 1em; }}\n"
      "table {{ border-collapse: collapse; margin: 0.5em 0; }}\n"
      "th, td {{ border: 1px solid #bbb; padding: 0.2em 0.6em; }}\n"
      "td {{ text-align: right; font-variant-numeric: tabular-nums; }}\n"
      "tbody th {{ text-align: left; font-weight: normal; }}\n"
      "figure {{ display: inline-block; margin: 0.5em; vertical-align: top; }}\n"
      "figure img {{ max-width: 100%; border: 1px solid #ddd; }}\n"
      "figure.plot img {{ width: 560px; }}\n"
      "figcaption {{ font-size: 0.9em; color: #444; max-width: 560px; }}\n"
      "</style>\n</head>\n<body>\n{}</body>\n</html>\n",
      HtmlEscape(title), body);
}

std::string GroupFiguresHtml(const fs::path& dir, const std::string& prefix,
                             const std::string& scenario, const std::string& plant) {
  std::string out;
  const std::string strip = "plots/" + ArmStripFile(scenario, plant);
  if (fs::exists(dir / strip)) {
    out += fmt::format(
        "<figure class=\"strip\"><a href=\"{0}\"><img src=\"{0}\" alt=\"the arm at a few "
        "instants\"></a><figcaption>The arm (each PCC section as its arc, connectors dark) at a "
        "few instants, first seed of each controller; reference dashed, tip path thin, obstacles "
        "grey.</figcaption></figure>\n",
        HtmlEscape(prefix + strip));
  }
  for (const auto& k : PlotKinds()) {
    const std::string png = fmt::format("plots/{}_{}.png", PlotStem(scenario, plant), k.kind);
    const std::string svg = fmt::format("plots/{}_{}.svg", PlotStem(scenario, plant), k.kind);
    if (!fs::exists(dir / png)) continue;
    const std::string target = fs::exists(dir / svg) ? svg : png;
    out += fmt::format(
        "<figure class=\"plot\"><a href=\"{}\"><img src=\"{}\" alt=\"{}\"></a><figcaption>{}"
        "</figcaption></figure>\n",
        HtmlEscape(prefix + target), HtmlEscape(prefix + png), HtmlEscape(k.kind),
        HtmlEscape(k.caption));
  }
  return out.empty() ? out : "<div class=\"figures\">\n" + out + "</div>\n";
}

void WriteSummaryHtml(const fs::path& dir, const std::vector<RunRecord>& runs,
                      const std::string& claims_markdown, const std::vector<std::string>& notes) {
  std::vector<std::pair<std::string, std::string>> groups;
  for (const auto& r : runs) {
    const auto g = std::make_pair(r.scenario.name, r.scenario.plant.name);
    if (std::find(groups.begin(), groups.end(), g) == groups.end()) groups.push_back(g);
  }
  std::string body;
  const std::string md = FormatSummaryMarkdown(runs);
  body += MarkdownToHtml(md, [&](const std::string& heading) {
    for (const auto& [scenario, plant] : groups) {
      if (heading == scenario + " on " + plant) return GroupFiguresHtml(dir, "", scenario, plant);
    }
    return std::string();
  });
  if (!claims_markdown.empty()) body += "<h2>Claims</h2>\n" + MarkdownToHtml(claims_markdown);
  if (!notes.empty()) {
    body += "<h2>Pictures left out</h2>\n<ul>\n";
    for (const auto& n : notes) body += "<li>" + HtmlEscape(n) + "</li>\n";
    body += "</ul>\n";
  }
  body += "<h2>Files</h2>\n<ul>\n";
  for (const char* f : {"summary.csv", "summary.md"}) {
    if (fs::exists(dir / f)) body += fmt::format("<li><a href=\"{0}\">{0}</a></li>\n", f);
  }
  body += "</ul>\n";
  WriteFileAtomic(dir / "summary.html", HtmlPage("softmpc summary", body));
}

std::string PaperFigureHtml(const fs::path& out, const std::string& figure,
                            const std::string& description, const std::vector<RunRecord>& runs,
                            const std::string& claims_markdown) {
  std::string table = FormatSummaryMarkdown(runs);
  const std::size_t groups = table.find("\n## ");
  table = groups == std::string::npos ? "" : table.substr(groups);  // drop the document title
  std::string html = fmt::format("<h1>Figure: {} ({})</h1>\n", HtmlEscape(figure),
                                 HtmlEscape(description));
  if (fs::exists(out / figure / "summary.html"))
    html += fmt::format("<p><a href=\"{0}/summary.html\">{0}/summary.html</a></p>\n",
                        HtmlEscape(figure));
  html += MarkdownToHtml(table, [&](const std::string& heading) {
    for (const auto& r : runs) {
      if (heading == r.scenario.name + " on " + r.scenario.plant.name)
        return GroupFiguresHtml(out / figure, figure + "/", r.scenario.name, r.scenario.plant.name);
    }
    return std::string();
  });
  if (!claims_markdown.empty()) html += "<h2>Claims</h2>\n" + MarkdownToHtml(claims_markdown);
  return html;
}

}  // namespace softmpc
