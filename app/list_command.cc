// `softmpc list [scenarios|suites|controllers|plants|arms]`: the shipped configuration files
// (from the config directory the other commands resolve: the working directory's config/, else
// $SOFTMPC_DATA_DIR/config, else the installed share/softmpc/config), each with the first line
// of its leading comment, and the controller and plant types this build registers.
#include <fmt/core.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "app/command_registry.h"
#include "controllers/mpc_options.h"
#include "experiments/components.h"

namespace softmpc::app {
namespace {

namespace fs = std::filesystem;

// The first comment line of a YAML file ("" if it starts with none), "…" added when the
// sentence goes on.
std::string Description(const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    if (line[0] != '#') return "";
    std::size_t start = line.find_first_not_of("# \t");
    if (start == std::string::npos) continue;
    std::string text = line.substr(start);
    while (!text.empty() && (text.back() == ' ' || text.back() == '\r')) text.pop_back();
    if (!text.empty() && text.back() != '.' && text.back() != ':' && text.back() != ')')
      text += " …";
    return text;
  }
  return "";
}

struct Row {
  std::string name, what;
};

void PrintRows(const std::string& title, const std::vector<Row>& rows) {
  fmt::print("{}\n", title);
  std::size_t width = 0;
  for (const auto& r : rows) width = std::max(width, r.name.size());
  for (const auto& r : rows) {
    if (r.what.empty())
      fmt::print("  {}\n", r.name);
    else
      fmt::print("  {:<{}}  {}\n", r.name, width, r.what);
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
