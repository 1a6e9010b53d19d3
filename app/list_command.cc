// `softmpc list [scenarios|suites|controllers|plants|arms]`: the shipped configuration files
// (from the config directory the other commands resolve: the working directory's config/, else
// $SOFTMPC_DATA_DIR/config, else the installed share/softmpc/config), each with the first
// sentence of its leading comment (whole, wrapped), and the controller and plant types this build
// registers.
#include <fmt/core.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "app/command_registry.h"
#include "controllers/mpc_options.h"
#include "experiments/components.h"

namespace softmpc::app {
namespace {

namespace fs = std::filesystem;

// The leading comment of a YAML file as one line of text ("" if the file starts with none).
std::string LeadingComment(const fs::path& file) {
  std::ifstream in(file);
  std::string line, text;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) {
      if (text.empty()) continue;
      break;
    }
    if (line[0] != '#') break;
    const std::size_t start = line.find_first_not_of("# \t");
    if (start == std::string::npos) continue;
    std::string part = line.substr(start);
    while (!part.empty() && part.back() == ' ') part.pop_back();
    text += (text.empty() ? "" : " ") + part;
  }
  return text;
}

// The sentences of `text`, each whole: a '.', '!' or '?' followed by a space ends one, and so does
// a ';' (what precedes it is a sentence of its own, ended here with '.'), but not inside
// parentheses, brackets or quotes, nor after "e.g.", "i.e.", "et al." and the like. Text after
// the last full stop is a sentence too.
std::vector<std::string> Sentences(const std::string& text) {
  static const char* const kAbbreviations[] = {"e.g", "i.e", "al", "cf", "eq", "vs", "Fig", "etc"};
  std::vector<std::string> out;
  int depth = 0;
  bool quoted = false;
  std::size_t start = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '"') quoted = !quoted;
    if (quoted) continue;
    if (c == '(' || c == '[' || c == '{') ++depth;
    if ((c == ')' || c == ']' || c == '}') && depth > 0) --depth;
    if (depth > 0 || (c != '.' && c != '!' && c != '?' && c != ';')) continue;
    if (i + 1 < text.size() && text[i + 1] != ' ') continue;  // 0.5, config/arms/x.yaml
    if (c == '.') {
      const std::size_t word = text.find_last_of(" (", i);
      const std::string last = text.substr(word == std::string::npos ? start : word + 1,
                                           i - (word == std::string::npos ? start : word + 1));
      bool abbreviation = false;
      for (const char* a : kAbbreviations) abbreviation = abbreviation || last == a;
      if (abbreviation) continue;
    }
    std::string sentence = text.substr(start, i - start);
    sentence += c == ';' ? '.' : c;
    out.push_back(sentence);
    start = text.find_first_not_of(' ', i + 1);
    if (start == std::string::npos) return out;
  }
  if (start < text.size()) out.push_back(text.substr(start));
  return out;
}

// `sentence` without its parenthetical remarks (" (...)", nested ones included).
std::string WithoutAsides(const std::string& sentence) {
  std::string out;
  int depth = 0;
  for (const char c : sentence) {
    if (c == '(') {
      if (depth++ == 0 && !out.empty() && out.back() == ' ') out.pop_back();
      continue;
    }
    if (c == ')' && depth > 0) {
      --depth;
      continue;
    }
    if (depth == 0) out += c;
  }
  return depth == 0 ? out : sentence;  // unbalanced: leave it as written
}

// What a configuration file is: the first whole sentence of its leading comment, passing over
// what every file's header says (its units, which keys are optional); a long one without its
// parenthetical remarks, so that it reads in a few lines.
std::string Description(const fs::path& file) {
  constexpr std::size_t kLong = 200;  // characters
  static const char* const kHeader[] = {"SI units", "Every key", "every key", "Segments are listed",
                                        "arm parameters written by"};
  for (const std::string& sentence : Sentences(LeadingComment(file))) {
    bool header = false;
    for (const char* h : kHeader) header = header || sentence.rfind(h, 0) == 0;
    if (header) continue;
    return sentence.size() > kLong ? WithoutAsides(sentence) : sentence;
  }
  return "";
}

struct Row {
  std::string name, what;
};

// Name and description side by side; a description longer than the line goes on below it, in
// its column, cut between words (never shortened).
void PrintRows(const std::string& title, const std::vector<Row>& rows) {
  constexpr std::size_t kLineWidth = 100;
  constexpr std::size_t kMinColumn = 40;  // the description's width at the least
  fmt::print("{}\n", title);
  std::size_t width = 0;
  for (const auto& r : rows) width = std::max(width, r.name.size());
  const std::size_t indent = 2 + width + 2;
  const std::size_t column = std::max(kMinColumn, kLineWidth > indent ? kLineWidth - indent : 0);
  for (const auto& r : rows) {
    if (r.what.empty()) {
      fmt::print("  {}\n", r.name);
      continue;
    }
    std::vector<std::string> lines{""};
    std::stringstream words(r.what);
    for (std::string word; words >> word;) {
      if (!lines.back().empty() && lines.back().size() + 1 + word.size() > column) lines.emplace_back();
      lines.back() += (lines.back().empty() ? "" : " ") + word;
    }
    fmt::print("  {:<{}}  {}\n", r.name, width, lines.front());
    for (std::size_t i = 1; i < lines.size(); ++i) fmt::print("{:{}}{}\n", "", indent, lines[i]);
  }
  if (rows.empty()) fmt::print("  (none)\n");
}

// The .yaml files of config/<kind>/ as the commands name them ("config/<kind>/<file>").
std::vector<Row> ConfigFiles(const std::string& kind, std::string* dir) {
  const std::string relative = "config/" + kind;
  *dir = ResolveResource(relative);
  std::error_code ec;
  if (!fs::is_directory(*dir, ec))
    throw std::runtime_error(fmt::format(
        "list: no {} directory (not in the working directory, $SOFTMPC_DATA_DIR or softmpc's "
        "installed files)",
        relative));
  std::vector<Row> rows;
  for (const auto& entry : fs::directory_iterator(*dir)) {
    if (!entry.is_regular_file() || entry.path().extension() != ".yaml") continue;
    rows.push_back({relative + "/" + entry.path().filename().string(), Description(entry.path())});
  }
  std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.name < b.name; });
  return rows;
}

void ListFiles(const std::string& kind) {
  std::string dir;
  const std::vector<Row> rows = ConfigFiles(kind, &dir);
  const std::string where = fs::weakly_canonical(dir).string();
  PrintRows(fmt::format("config/{}/ files (from {}):", kind, where), rows);
}

void ListControllerTypes() {
  std::vector<Row> rows;
  for (const auto& type : AvailableControllerTypes()) {
    std::string what;
    for (const MpcVariant& v : MpcVariants())
      if (type == v.type) what = v.summary;
    // The other controllers' one-line summaries (their files' headers are paragraphs).
    static const std::vector<std::pair<std::string, std::string>> kOthers = {
        {"quasi_static", "the paper's baseline: IK + static pressure, closed on the measured tip"},
        {"osc", "the lab's operational-space control at the tip (80 Hz; docs/baselines.md)"},
        {"inverse_dynamics", "the lab's task-space inverse dynamics (50 Hz; docs/baselines.md)"},
        {"curvature_pid", "the lab's PID per curvature coordinate on the IK of the reference (50 Hz)"},
    };
    for (const auto& [name, summary] : kOthers)
      if (what.empty() && type == name) what = summary;
    if (what.empty()) {
      const std::string file = ResolveResource("config/controllers/" + type + ".yaml");
      if (fs::is_regular_file(file)) what = Description(file);
    }
    rows.push_back({type, what});
  }
  PrintRows("controller types (a scenario's controller.type; defaults in "
            "config/controllers/<type>.yaml):",
            rows);
}

void ListPlantTypes() {
  std::vector<Row> rows;
  for (const auto& type : AvailablePlantTypes()) {
    const std::string file = ResolveResource("config/plants/" + type + ".yaml");
    rows.push_back({type, fs::is_regular_file(file) ? Description(file) : ""});
  }
  PrintRows("plant types (a scenario's plant.type, --plant TYPE; options in "
            "config/plants/<type>.yaml):",
            rows);
}

const std::vector<std::string> kKinds = {"scenarios", "suites", "controllers", "plants", "arms"};

int RunList(const std::string& what) {
  bool first = true;
  for (const auto& kind : kKinds) {
    if (!what.empty() && what != kind) continue;
    if (!first) fmt::print("\n");
    first = false;
    if (kind == "controllers") {
      ListControllerTypes();
      fmt::print("\n");
    }
    if (kind == "plants") {
      ListPlantTypes();
      fmt::print("\n");
    }
    ListFiles(kind);
  }
  return 0;
}

CommandRegistrar registrar("list", [](CLI::App& parent) {
  auto what = std::make_shared<std::string>();
  CLI::App* cmd = parent.add_subcommand(
      "list", "List the shipped scenarios, suites, controllers, plants and arms (files and types)");
  cmd->add_option("what", *what, "Only this kind: scenarios, suites, controllers, plants or arms")
      ->check(CLI::IsMember(kKinds));
  return CommandHandle{cmd, [what] { return RunList(*what); }};
});

}  // namespace
}  // namespace softmpc::app
