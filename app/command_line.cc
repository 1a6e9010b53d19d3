#include "app/command_line.h"

#include <fmt/core.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <cstdio>
#include <memory>

#if defined(SOFTMPC_HAVE_GIT_REVISION)
#include "experiments/git_revision.h"  // generated at build time (experiments/git_revision.cmake)
#endif

namespace softmpc::app {
namespace {

// CLI11's help with the defaults where a reader looks for them: "--frames INT >= 1   GIF frames
// at most (default: 120)" rather than CLI11's "--frames INT:POSITIVE=120". The type column shows a
// check's own description (a range, a set of values) in place of the bare type.
class HelpFormatter : public CLI::Formatter {
 public:
  std::string make_option_opts(const CLI::Option* opt) const override {
    std::string out;
    if (!opt->get_option_text().empty()) return " " + opt->get_option_text();
    if (opt->get_type_size() != 0) {
      std::string type = opt->get_type_name();
      if (const auto colon = type.find(':'); colon != std::string::npos) type = type.substr(colon + 1);
      std::replace(type.begin(), type.end(), ':', ' ');
      if (!type.empty()) out += " " + type;
      if (opt->get_expected_max() == CLI::detail::expected_max_vector_size)
        out += " ...";
      else if (opt->get_expected_min() > 1)
        out += fmt::format(" x {}", opt->get_expected());
      if (opt->get_required()) out += " REQUIRED";
    }
    return out;
  }
  std::string make_option_desc(const CLI::Option* opt) const override {
    std::string desc = opt->get_description();
    const std::string d = opt->get_default_str();
    // A description that speaks of its default itself ("default: the scenario's") keeps it.
    if (opt->get_type_size() != 0 && !opt->get_required() && !d.empty() && d != "[]" &&
        desc.find("default") == std::string::npos)
      desc += fmt::format(" (default: {})", d);
    std::string others;
    for (const CLI::Option* other : opt->get_excludes())
      others += (others.empty() ? "" : ", ") + other->get_name();
    if (!others.empty()) desc += " (not with " + others + ")";
    return desc;
  }
};

}  // namespace

std::vector<CommandEntry>& CommandRegistry() {
  static std::vector<CommandEntry> registry;
  return registry;
}

std::string ResolveResource(const std::string& path) {
  namespace fs = std::filesystem;
  if (fs::exists(path)) return path;
  if (const char* dir = std::getenv("SOFTMPC_DATA_DIR")) {
    fs::path p = fs::path(dir) / path;
    if (fs::exists(p)) return p.string();
  }
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    fs::path p = exe.parent_path().parent_path() / "share" / "softmpc" / path;
    if (fs::exists(p)) return p.string();
  }
  return path;  // let the caller report it missing, with its own context
}

std::string VersionString() {
#if defined(SOFTMPC_HAVE_GIT_REVISION)
  const std::string revision = SOFTMPC_GIT_REVISION;
#else
  const std::string revision = "unknown";
#endif
  std::string v = std::string("softmpc ") + SOFTMPC_VERSION;
  if (revision != "unknown") v += " (git " + revision + ")";
  return v;
}

std::string StripLibraryPrefix(const std::string& what) {
  if (!what.empty() && what[0] == '[') {
    const auto end = what.find("] ");
    if (end != std::string::npos) return what.substr(end + 2);
  }
  return what;
}

CommandLine::CommandLine()
    : app_("softmpc: model predictive control of soft pneumatic continuum arms") {
  app_.require_subcommand(1);
  // --help shows every option's default (options added below inherit this).
  app_.option_defaults()->always_capture_default();
  app_.formatter(std::make_shared<HelpFormatter>());
  app_.footer(
      "Exit status: 0 success; 1 an error; 2 a usage or configuration error (the command line\n"
      "or a configuration file refused, nothing run); 3 a run did not complete (plant failure or\n"
      "early end) or, with paper --check, a claim failed; 130 interrupted (Ctrl-C).");
  app_.set_version_flag("--version", VersionString(),
                        "Print the version (and the git revision this build was made from)");
  auto& registry = CommandRegistry();
  std::sort(registry.begin(), registry.end(),
            [](const auto& a, const auto& b) { return a.name < b.name; });
  for (auto& entry : registry) handles_.push_back(entry.setup(app_));
}

int CommandLine::RunParsed() {
  for (auto& handle : handles_) {
    if (handle.subcommand->parsed()) return handle.run();
  }
  return 0;
}

int CommandLine::ReportParseError(const CLI::ParseError& e) {
  const std::string name = e.get_name();
  if (name == "CallForHelp" || name == "CallForAllHelp" || name == "CallForVersion" ||
      e.get_exit_code() == 0)
    return app_.exit(e);  // prints the help or the version to stdout, exit 0
  CLI::App* command = nullptr;
  for (CLI::App* sub : app_.get_subcommands()) command = sub;
  std::string what = e.what();
  // CLI11's "Could not convert: --seed = -1" as what the option takes.
  static const std::string kConvert = "Could not convert: ";
  if (command != nullptr && what.rfind(kConvert, 0) == 0) {
    const std::string rest = what.substr(kConvert.size());
    const auto eq = rest.find(" = ");
    const CLI::Option* opt = nullptr;
    if (eq != std::string::npos) {
      try {
        opt = command->get_option(rest.substr(0, eq));
      } catch (const CLI::OptionNotFound&) {
      }
    }
    if (opt != nullptr) {
      const std::string type = opt->get_type_name().substr(0, opt->get_type_name().find(':'));
      const std::string kind = type == "UINT"    ? "a non-negative integer"
                               : type == "INT"   ? "an integer"
                               : type == "FLOAT" ? "a number"
                                                 : "a " + type;
      what = fmt::format("{}: expected {}, got '{}'", rest.substr(0, eq), kind,
                         rest.substr(eq + 3));
    }
  }
  if (command == nullptr) {
    std::string names;
    for (const CLI::App* sub : app_.get_subcommands({})) {
      if (!sub->get_name().empty()) names += (names.empty() ? "" : ", ") + sub->get_name();
    }
    const std::vector<std::string> rest = app_.remaining();
    if (!rest.empty() && !rest.front().empty() && rest.front()[0] != '-')
      what = fmt::format("'{}' is not a softmpc command (commands: {})", rest.front(), names);
    else if (!rest.empty())
      what = fmt::format("{} is not an option of softmpc itself; give a command first "
                         "(commands: {})",
                         rest.front(), names);
    else
      what = fmt::format("no command given (commands: {})", names);
  }
  fmt::print(stderr, "softmpc: error: {}\nsoftmpc: see 'softmpc {}--help'\n", what,
             command ? command->get_name() + " " : "");
  return kExitUsage;
}

int CommandLine::Run(const std::vector<std::string>& args) {
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 parses from the back
  app_.parse(reversed);
  return RunParsed();
}

}  // namespace softmpc::app
