#include "reports/report.h"

#include <fcntl.h>
#include <fmt/core.h>
#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>

#include "experiments/output.h"
#include "experiments/suite_runner.h"

extern char** environ;

namespace softmpc {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

RunRecord LoadRun(const fs::path& dir) {
  RunRecord r;
  const fs::path meta_file = dir / "meta.json";
  json meta;
  try {
    meta = json::parse(ReadFile(meta_file));
  } catch (const json::parse_error& e) {
    throw std::runtime_error(
        fmt::format("{}: not valid JSON (at byte {})", meta_file.string(), e.byte));
  }
  auto bad = [&](const std::string& key, const std::string& why) {
    throw std::runtime_error(fmt::format("{}: '{}': {}", meta_file.string(), key, why));
  };
  if (!meta.is_object()) bad("", "expected a JSON object");
  auto get = [&](const char* key, json::value_t type, const json& fallback) -> json {
    if (!meta.contains(key)) return fallback;
    const json& v = meta[key];
    const bool ok = type == json::value_t::number_float     ? v.is_number()
                    : type == json::value_t::number_integer ? v.is_number_integer()
                                                            : v.type() == type;
    if (!ok) bad(key, fmt::format("expected a {}, got {}", json(fallback).type_name(), v.dump()));
    return v;
  };
  r.id = get("run_id", json::value_t::string, dir.filename().string()).get<std::string>();
  r.index = static_cast<int>(get("index", json::value_t::number_integer, 0).get<std::int64_t>());
  r.p_max_pa = get("p_max_Pa", json::value_t::number_float, 0.0).get<double>();
  if (!std::isfinite(r.p_max_pa) || r.p_max_pa < 0) bad("p_max_Pa", "must be >= 0");
  r.plant_status = get("plant_status", json::value_t::string, "ok").get<std::string>();
  r.solver = get("solver", json::value_t::string, "").get<std::string>();
  if (!meta.contains("scenario")) bad("scenario", "missing");
  r.scenario =
      ParseScenario(meta.at("scenario"), meta_file.string(), nullptr, /*check_files=*/false);
  const fs::path log_file = dir / "log.csv";
  r.log = ReadLogCsv(log_file.string());
  CheckLogForMetrics(r.log, log_file.string());
  r.metrics = ComputeMetrics(r.log, MetricsOptionsFor(r.scenario, r.p_max_pa));
  r.plant_problem = PlantProblem(dir);
  // A log shorter than the scenario is an incomplete run whatever meta.json says.
  if (r.plant_problem.empty() &&
      static_cast<std::int64_t>(r.log.rows.size()) < r.scenario.control_steps()) {
    r.plant_problem =
        fmt::format("ended early: {} of {} rows", r.log.rows.size(), r.scenario.control_steps());
  }
  r.metrics.plant_failures = r.plant_problem.empty() ? 0 : 1;
  if (meta.contains("faults")) {
    const json& f = meta["faults"];
    if (!f.is_array()) bad("faults", "expected a list of {type, active_steps}");
    for (std::size_t i = 0; i < f.size(); ++i) {
      const std::string key = fmt::format("faults[{}]", i);
      if (!f[i].is_object() || !f[i].contains("type") || !f[i]["type"].is_string() ||
          !f[i].contains("active_steps") || !f[i]["active_steps"].is_number_integer())
        bad(key, "expected {type: string, active_steps: integer}");
      RunRecord::Fault fault;
      fault.type = f[i]["type"].get<std::string>();
      fault.active_steps = static_cast<long>(f[i]["active_steps"].get<std::int64_t>());
      if (f[i].contains("detected_steps")) {
        if (!f[i]["detected_steps"].is_number_integer() || f[i]["detected_steps"].get<std::int64_t>() < 0)
          bad(key + ".detected_steps", "expected an integer >= 0");
        fault.detected_steps = static_cast<long>(f[i]["detected_steps"].get<std::int64_t>());
      }
      r.faults.push_back(fault);
    }
  }
  if (meta.contains("detections")) {
    const json& d = meta["detections"];
    if (!d.is_object()) bad("detections", "expected a map of detector: steps");
    long total = 0;
    for (const auto& [name, v] : d.items()) {
      if (!v.is_number_integer() || v.get<std::int64_t>() < 0)
        bad("detections." + name, "expected an integer >= 0");
      if (name == "false_detections")
        r.false_detections = static_cast<long>(v.get<std::int64_t>());
      else
        total += static_cast<long>(v.get<std::int64_t>());
    }
    if (r.false_detections < 0) bad("detections.false_detections", "missing");
    r.detections = total;
  }
  return r;
}

std::string Num(double v) { return std::isfinite(v) ? fmt::format("{}", v) : "nan"; }

std::string Short(double v) {
  if (!std::isfinite(v)) return "–";
  return fmt::format("{:.4g}", v);
}

}  // namespace

std::vector<RunRecord> LoadRuns(const fs::path& dir) {
  std::vector<RunRecord> runs;
  if (fs::exists(dir / "meta.json")) {
    runs.push_back(LoadRun(dir));
    return runs;
  }
  const fs::path root = dir / "runs";
  if (!fs::is_directory(root))
    throw std::runtime_error(fmt::format("{}: no runs/ directory", dir.string()));
  for (const auto& e : fs::directory_iterator(root)) {
    if (!e.is_directory() || e.path().filename().string().rfind(".tmp-", 0) == 0) continue;
    if (!fs::exists(e.path() / "meta.json")) continue;
    runs.push_back(LoadRun(e.path()));
  }
  std::sort(runs.begin(), runs.end(), [](const RunRecord& a, const RunRecord& b) {
    return a.index != b.index ? a.index < b.index : a.id < b.id;
  });
  return runs;
}

std::string FormatSummaryCsv(const std::vector<RunRecord>& runs) {
  std::string out =
      "scenario,controller,solver,plant,seed,run,samples,rmse_m,max_err_m,rmse_plane_m,max_err_plane_m,"
      "mean_lag_s,solve_ms_p50,solve_ms_p99,solve_ms_max,limit_violations,deadline_misses,"
      "fallbacks,"
      "min_clearance_m,obstacle_hits,contacts,corner_overshoot_m,path_ratio,plant_status,"
      "plant_failures,capped_solves,overruns,detections,false_detections\n";
  for (const auto& r : runs) {
    const RunMetrics& m = r.metrics;
    out += fmt::format(
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
        r.scenario.name, r.scenario.controller.name, r.solver, r.scenario.plant.name, r.scenario.seed, r.id,
        m.samples, Num(m.rmse_m), Num(m.max_err_m), Num(m.rmse_plane_m), Num(m.max_err_plane_m),
        Num(m.mean_lag_s), Num(m.solve_ms_p50), Num(m.solve_ms_p99), Num(m.solve_ms_max),
        m.limit_violations, m.deadline_misses, m.fallbacks, Num(m.min_clearance_m), m.obstacle_hits,
        m.contacts, Num(m.corner_overshoot_m), Num(m.path_ratio), r.plant_status, m.plant_failures,
        m.capped_solves, m.overruns, r.detections, r.false_detections);
  }
  return out;
}

namespace {

// Runs grouped by (scenario, plant), groups and controllers in first-appearance order.
struct Group {
  std::string scenario, plant;
  std::vector<std::string> controllers;
  std::map<std::string, std::vector<const RunRecord*>> by_controller;
};

std::vector<Group> GroupRuns(const std::vector<RunRecord>& runs) {
  std::vector<Group> groups;
  for (const auto& r : runs) {
    auto it = std::find_if(groups.begin(), groups.end(), [&](const Group& g) {
      return g.scenario == r.scenario.name && g.plant == r.scenario.plant.name;
    });
    if (it == groups.end()) {
      groups.push_back({r.scenario.name, r.scenario.plant.name, {}, {}});
      it = groups.end() - 1;
    }
    const std::string& c = r.scenario.controller.name;
    if (!it->by_controller.count(c)) it->controllers.push_back(c);
    it->by_controller[c].push_back(&r);
  }
  return groups;
}

double Mean(const std::vector<const RunRecord*>& runs, double RunMetrics::*field) {
  double sum = 0;
  int n = 0;
  for (const auto* r : runs) {
    const double v = r->metrics.*field;
    if (std::isfinite(v)) {
      sum += v;
      ++n;
    }
  }
  return n ? sum / n : NAN;
}

double Sum(const std::vector<const RunRecord*>& runs, int RunMetrics::*field) {
  double s = 0;
  for (const auto* r : runs) s += r->metrics.*field;
  return s;
}

}  // namespace

std::string FormatSummaryMarkdown(const std::vector<RunRecord>& runs) {
  std::string out = "# softmpc summary\n\n";
  out +=
      "Means over seeds (counts are totals). Tracking metrics skip the first `metrics.skip_s` of "
      "each run; "
      "see summary.csv for every run. Overruns are solves longer than the control period, "
      "whatever the delay model.\n";
  std::vector<const RunRecord*> incomplete;
  for (const auto& r : runs) {
    if (!r.plant_problem.empty()) incomplete.push_back(&r);
  }
  if (!incomplete.empty()) {
    out += fmt::format(
        "\n**{} of {} runs did not complete** (plant failure or early end; their metrics cover "
        "only the part before it):\n\n",
        incomplete.size(), runs.size());
    for (const auto* r : incomplete) out += fmt::format("- {}: {}\n", r->id, r->plant_problem);
  }
  for (const auto& g : GroupRuns(runs)) {
    out += fmt::format("\n## {} on {}\n\n| metric |", g.scenario, g.plant);
    for (const auto& c : g.controllers) out += fmt::format(" {} |", c);
    out += "\n|---|";
    for (std::size_t i = 0; i < g.controllers.size(); ++i) out += "---:|";
    out += "\n";
    auto row_mean = [&](const char* label, double RunMetrics::*f) {
      out += fmt::format("| {} |", label);
      for (const auto& c : g.controllers)
        out += fmt::format(" {} |", Short(Mean(g.by_controller.at(c), f)));
      out += "\n";
    };
    auto row_sum = [&](const char* label, int RunMetrics::*f) {
      out += fmt::format("| {} |", label);
      for (const auto& c : g.controllers)
        out += fmt::format(" {} |", Sum(g.by_controller.at(c), f));
      out += "\n";
    };
    out += "| runs (seeds) |";
    for (const auto& c : g.controllers) out += fmt::format(" {} |", g.by_controller.at(c).size());
    out += "\n";
    row_mean("RMSE (m)", &RunMetrics::rmse_m);
    row_mean("max error (m)", &RunMetrics::max_err_m);
    row_mean("in-plane RMSE (m)", &RunMetrics::rmse_plane_m);
    row_mean("mean lag (s)", &RunMetrics::mean_lag_s);
    row_mean("path ratio", &RunMetrics::path_ratio);
    row_mean("solve p50 (ms)", &RunMetrics::solve_ms_p50);
    row_mean("solve p99 (ms)", &RunMetrics::solve_ms_p99);
    row_mean("solve max (ms)", &RunMetrics::solve_ms_max);
    row_sum("limit violations", &RunMetrics::limit_violations);
    row_sum("deadline misses", &RunMetrics::deadline_misses);
    row_sum("fallbacks", &RunMetrics::fallbacks);
    row_sum("capped solves", &RunMetrics::capped_solves);
    row_sum("overruns (solve > period)", &RunMetrics::overruns);
    row_sum("plant failures (runs)", &RunMetrics::plant_failures);
    bool obstacles = false, square = false;
    for (const auto& [c, rs] : g.by_controller) {
      for (const auto* r : rs) {
        obstacles = obstacles || !r->scenario.obstacles.empty();
        square = square || std::isfinite(r->metrics.corner_overshoot_m);
      }
    }
    if (obstacles) {
      row_mean("min clearance (m)", &RunMetrics::min_clearance_m);
      row_sum("obstacle hits (rows)", &RunMetrics::obstacle_hits);
      row_sum("contacts (rows)", &RunMetrics::contacts);
    }
    if (square) row_mean("corner overshoot (m)", &RunMetrics::corner_overshoot_m);
  }
  return out;
}

namespace {

bool RunGnuplot(const std::string& exe, const fs::path& dir, const fs::path& script,
                std::string* why) {
  pid_t pid = 0;
  std::string script_s = script.string();
  std::vector<char*> argv{const_cast<char*>(exe.c_str()), const_cast<char*>(script_s.c_str()),
                          nullptr};
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  // gnuplot resolves relative paths against its working directory: run it in the plot dir.
  posix_spawn_file_actions_addchdir_np(&actions, dir.c_str());
  const int rc = posix_spawnp(&pid, exe.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    *why = fmt::format("cannot run '{}': {}", exe, std::strerror(rc));
    return false;
  }
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    *why = fmt::format("'{} {}' failed (exit status {})", exe, script_s,
                       WIFEXITED(status) ? WEXITSTATUS(status) : -1);
    return false;
  }
  return true;
}

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("''") : std::string(1, c);
  return q + "'";
}

}  // namespace

bool WritePlots(const std::vector<RunRecord>& runs, const fs::path& plot_dir,
                const PlotOptions& options, std::string* why) {
  fs::create_directories(plot_dir);
  bool ok = true;
  for (const auto& g : GroupRuns(runs)) {
    const std::string stem = fmt::format("{}__{}", g.scenario, g.plant);
    // One data file per controller (its first seed): t ref_x ref_y tip_x tip_y err_3d.
    std::vector<std::pair<std::string, std::string>> series;  // controller, file
    const RunRecord* first = g.by_controller.at(g.controllers.front()).front();
    for (const auto& c : g.controllers) {
      const RunRecord* r = g.by_controller.at(c).front();
      std::string dat = "# time_s ref_x_m ref_y_m tip_x_m tip_y_m err_m\n";
      for (const auto& row : r->log.rows) {
        dat += fmt::format("{} {} {} {} {} {}\n", row.time_s, row.ref.x(), row.ref.y(), row.tip.x(),
                           row.tip.y(), (row.tip - row.ref).norm());
      }
      const std::string file = fmt::format("{}__{}.dat", stem, c);
      WriteFileAtomic(plot_dir / file, dat);
      series.emplace_back(c, file);
    }
    std::string gp;
    gp += "set datafile commentschars '#'\n";
    gp += "set grid\nset key outside right\n";
    auto terminals = [&](const std::string& kind, const std::string& body) {
      if (options.png) {
        gp += fmt::format("set terminal pngcairo size 900,700 noenhanced\nset output {}\n{}",
                          Quote(stem + "_" + kind + ".png"), body);
      }
      if (options.svg) {
        gp += fmt::format("set terminal svg size 900,700 noenhanced\nset output {}\n{}",
                          Quote(stem + "_" + kind + ".svg"), body);
      }
    };
    std::string xy =
        fmt::format("set title {}\nset xlabel 'x (m)'\nset ylabel 'y (m)'\nset size ratio -1\n",
                    Quote(fmt::format("{} on {}: tip path (xy)", g.scenario, g.plant)));
    xy += "unset object\n";
    int obj = 1;
    for (const auto& ob : first->scenario.obstacles) {
      xy += fmt::format(
          "set object {} circle at {},{} size {} fc rgb 'gray' fs transparent solid 0.4 border lc "
          "rgb 'black'\n",
          obj++, ob.centre_m.x(), ob.centre_m.y(), ob.radius_m);
    }
    xy += fmt::format("plot {} using 2:3 with lines lw 2 dt 2 lc rgb 'black' title 'reference'",
                      Quote(series.front().second));
    for (const auto& [c, file] : series)
      xy += fmt::format(", {} using 4:5 with lines lw 1.5 title {}", Quote(file), Quote(c));
    xy += "\n";
    terminals("xy", xy);
    std::string err = fmt::format(
        "set title {}\nset xlabel 'time (s)'\nset ylabel 'tracking error (m)'\nset size "
        "noratio\nunset object\n",
        Quote(fmt::format("{} on {}: tracking error", g.scenario, g.plant)));
    err += "plot ";
    for (std::size_t i = 0; i < series.size(); ++i) {
      err += fmt::format("{}{} using 1:6 with lines lw 1.5 title {}", i ? ", " : "",
                         Quote(series[i].second), Quote(series[i].first));
    }
    err += "\n";
    terminals("error", err);
    gp += "unset output\n";
    const fs::path script = plot_dir / (stem + ".gp");
    WriteFileAtomic(script, gp);
    std::string problem;
    const bool this_ok = RunGnuplot(options.gnuplot, plot_dir, script.filename(), &problem);
    if (!this_ok) {
      ok = false;
      *why = problem;
      break;
    }
  }
  return ok;
}

ReportResult WriteReport(const fs::path& dir, const ReportOptions& options) {
  const std::vector<RunRecord> runs = LoadRuns(dir);
  if (runs.empty())
    throw std::runtime_error(fmt::format("{}: no finished runs to report", dir.string()));
  ReportResult result;
  result.runs = static_cast<int>(runs.size());
  WriteFileAtomic(dir / "summary.csv", FormatSummaryCsv(runs));
  WriteFileAtomic(dir / "summary.md", FormatSummaryMarkdown(runs));
  if (options.plots)
    result.plots_ok = WritePlots(runs, dir / "plots", options.plot, &result.plot_problem);
  return result;
}

}  // namespace softmpc
