#include "reports/report.h"
#include "reports/sweep_plot.h"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <thread>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>

#include "controllers/joint_set.h"
#include "controllers/mpc_controller.h"
#include "experiments/components.h"
#include "experiments/output.h"
#include "experiments/reference.h"
#include "experiments/suite_runner.h"
#include "reports/arm_pictures.h"
#include "reports/gnuplot.h"
#include "reports/html.h"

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
      "plant_failures,capped_solves,overruns,detections,false_detections,sweep,sweep_value,"
      "min_arm_clearance_m,arm_obstacle_hits,rmse_away_m\n";
  for (const auto& r : runs) {
    const RunMetrics& m = r.metrics;
    out += fmt::format(
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},"
        "{},{},{}\n",
        r.scenario.name, r.scenario.controller.name, r.solver, r.scenario.plant.name, r.scenario.seed, r.id,
        m.samples, Num(m.rmse_m), Num(m.max_err_m), Num(m.rmse_plane_m), Num(m.max_err_plane_m),
        Num(m.mean_lag_s), Num(m.solve_ms_p50), Num(m.solve_ms_p99), Num(m.solve_ms_max),
        m.limit_violations, m.deadline_misses, m.fallbacks, Num(m.min_clearance_m), m.obstacle_hits,
        m.contacts, Num(m.corner_overshoot_m), Num(m.path_ratio), r.plant_status, m.plant_failures,
        m.capped_solves, m.overruns, r.detections, r.false_detections, r.scenario.sweep_name,
        r.scenario.sweep_name.empty() ? std::string() : Num(r.scenario.sweep_value),
        Num(m.min_arm_clearance_m), m.arm_obstacle_hits, Num(m.rmse_away_m));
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
    // Lengths in mm in the human-readable table (summary.csv keeps SI).
    auto row_mm = [&](const char* label, double RunMetrics::*f) {
      out += fmt::format("| {} |", label);
      for (const auto& c : g.controllers) {
        const double v = Mean(g.by_controller.at(c), f);
        out += std::isfinite(v) ? fmt::format(" {:.2f} |", 1e3 * v) : std::string(" – |");
      }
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
    out += "\n| rate (Hz) |";  // each controller's own control rate
    for (const auto& c : g.controllers) {
      std::vector<double> rates;
      for (const auto* r : g.by_controller.at(c))
        if (std::find(rates.begin(), rates.end(), r->scenario.control_rate_hz) == rates.end())
          rates.push_back(r->scenario.control_rate_hz);
      std::string text;
      for (double v : rates) text += fmt::format("{}{:g}", text.empty() ? "" : ", ", v);
      out += fmt::format(" {} |", text);
    }
    out += "\n";
    row_mm("RMSE (mm)", &RunMetrics::rmse_m);
    row_mm("max error (mm)", &RunMetrics::max_err_m);
    row_mm("in-plane RMSE (mm)", &RunMetrics::rmse_plane_m);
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
      row_mm("min clearance (mm)", &RunMetrics::min_clearance_m);
      row_sum("obstacle hits (rows)", &RunMetrics::obstacle_hits);
      row_mm("min whole-arm clearance (mm)", &RunMetrics::min_arm_clearance_m);
      row_sum("whole-arm obstacle hits (rows)", &RunMetrics::arm_obstacle_hits);
      row_mm("RMSE away from obstacles (mm)", &RunMetrics::rmse_away_m);
      row_sum("contacts (rows)", &RunMetrics::contacts);
    }
    if (square) row_mm("corner overshoot (mm)", &RunMetrics::corner_overshoot_m);
  }
  return out;
}

namespace {

// soft_mpc's reachable part of one lap of the reference: the points that some q in its joint set
// brings the tip to within 2 mm of (ReachableInSet), the set built again from the run's
// scenario as the run built it; blank lines between reachable stretches. Empty when the set
// cannot be rebuilt (e.g. a moved run directory without its arm file).
std::string ReachableArc(const Scenario& s) {
  constexpr int kPoints = 360;
  constexpr double kTolerance_m = 0.002;
  try {
    const ArmModel arm = ArmModel::FromYaml(s.arm_file);
    const std::unique_ptr<Controller> c = MakeScenarioController(s, arm);
    const auto* mpc = dynamic_cast<const MpcController*>(c.get());
    if (mpc == nullptr || mpc->joint_set().A.size() == 0) return "";
    const Reference ref(s.reference);
    const double lap = s.reference.period_s > 0 ? s.reference.period_s : ref.EndTime();
    ArmData data = arm.MakeData();
    Eigen::VectorXd q;
    std::string out = "# x_m y_m: the reference reachable in soft_mpc's joint set\n";
    bool in = false;
    for (int k = 0; k <= kPoints; ++k) {
      const Eigen::Vector3d p = ref.At(s.reference.start_s + lap * k / kPoints);
      if (ReachableInSet(arm, data, mpc->joint_set(), p, kTolerance_m, &q)) {
        out += fmt::format("{} {}\n", p.x(), p.y());
        in = true;
      } else if (in) {
        out += "\n";
        in = false;
      }
    }
    return out;
  } catch (const std::exception&) {
    return "";
  }
}

// Which seed a group's plots show (each controller's first run): "seed 3", "seed 3 (first of
// 5)", or "each controller's first seed" when they differ.
template <typename Group>
std::string SeedLabel(const Group& g) {
  std::set<std::uint64_t> seeds;
  std::size_t most = 0;
  for (const auto& c : g.controllers) {
    const auto& runs = g.by_controller.at(c);
    seeds.insert(runs.front()->scenario.seed);
    most = std::max(most, runs.size());
  }
  std::string label = seeds.size() == 1 ? fmt::format("seed {}", *seeds.begin())
                                        : std::string("each controller's first seed");
  if (most > 1) label += fmt::format(" (first of {})", most);
  return label;
}

// Every controller of the runs, in first-appearance order: its index picks its colour.
std::map<std::string, int> ControllerIndex(const std::vector<RunRecord>& runs) {
  std::map<std::string, int> index;
  for (const auto& r : runs) {
    const std::string& c = r.scenario.controller.name;
    if (!index.count(c)) index.emplace(c, static_cast<int>(index.size()));
  }
  return index;
}

// Columns of the per-controller .dat files (1-based, as gnuplot counts).
struct DatColumns {
  int nq = 0, nc = 0;
  static constexpr int kTime = 1, kRefX = 2, kRefY = 3, kTipX = 4, kTipY = 5, kErrM = 6,
                       kErrMm = 7, kRefZ = 8, kTipZ = 9, kSolveMs = 10, kFirstQ = 11;
  int q(int i) const { return kFirstQ + i; }
  int dq(int i) const { return kFirstQ + nq + i; }
  int p_cmd(int j) const { return kFirstQ + 2 * nq + j; }
  int p_meas(int j) const { return kFirstQ + 2 * nq + nc + j; }
};

std::string DatFile(const RunRecord& r) {
  std::string dat =
      "# time_s ref_x_m ref_y_m tip_x_m tip_y_m err_m err_mm ref_z_m tip_z_m solve_ms";
  for (int i = 0; i < r.log.nq; ++i) dat += fmt::format(" q{}_rad", i);
  for (int i = 0; i < r.log.nq; ++i) dat += fmt::format(" dq{}_radps", i);
  for (int j = 0; j < r.log.num_chambers; ++j) dat += fmt::format(" p_cmd{}_kPa", j);
  for (int j = 0; j < r.log.num_chambers; ++j) dat += fmt::format(" p_meas{}_kPa", j);
  dat += "\n";
  for (const auto& row : r.log.rows) {
    const double err = (row.tip - row.ref).norm();
    dat += fmt::format("{} {} {} {} {} {} {} {} {} {}", row.time_s, row.ref.x(), row.ref.y(),
                       row.tip.x(), row.tip.y(), err, 1e3 * err, row.ref.z(), row.tip.z(),
                       row.solve_ms);
    for (int i = 0; i < r.log.nq; ++i) dat += fmt::format(" {}", row.q[i]);
    for (int i = 0; i < r.log.nq; ++i) dat += fmt::format(" {}", row.dq[i]);
    for (int j = 0; j < r.log.num_chambers; ++j) dat += fmt::format(" {}", 1e-3 * row.p_cmd[j]);
    for (int j = 0; j < r.log.num_chambers; ++j) dat += fmt::format(" {}", 1e-3 * row.p_meas[j]);
    dat += "\n";
  }
  return dat;
}

}  // namespace

const std::vector<PlotKind>& PlotKinds() {
  static const std::vector<PlotKind> kinds = {
      {"xy", "tip path from above against the reference, obstacles drawn"},
      {"error", "tracking error (mm) over time"},
      {"z", "tip height z against the reference's (m)"},
      {"pressure", "chamber pressures, commanded (solid) and measured (dashed), against 0 and p_max"},
      {"q", "curvature q (rad) and its rate q̇ (rad/s), per coordinate"},
      {"solve", "solve time against the control period (ms)"},
  };
  return kinds;
}

std::string PlotStem(const std::string& scenario, const std::string& plant) {
  return fmt::format("{}__{}", scenario, plant);
}

bool WritePlots(const std::vector<RunRecord>& runs, const fs::path& plot_dir,
                const PlotOptions& options, std::string* why) {
  fs::create_directories(plot_dir);
  const std::map<std::string, int> colour_of = ControllerIndex(runs);
  const auto groups = GroupRuns(runs);
  const int jobs = options.jobs > 0 ? options.jobs
                                    : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  GnuplotPool pool(options.gnuplot, jobs);
  int next_report = 0;
  auto report_progress = [&](int done) {
    if (!options.progress || groups.size() < 10 || done < next_report) return;
    options.progress(fmt::format("plots: {} of {} scenario × plant groups", done, groups.size()));
    next_report = done + static_cast<int>(groups.size()) / 10;
  };
  for (const auto& g : groups) {
    report_progress(pool.started());
    const std::string stem = PlotStem(g.scenario, g.plant);
    // One data file per controller (its first seed).
    struct Series {
      std::string controller, file, colour;
      const RunRecord* run;
    };
    std::vector<Series> series;
    const RunRecord* first = g.by_controller.at(g.controllers.front()).front();
    for (const auto& c : g.controllers) {
      const RunRecord* r = g.by_controller.at(c).front();
      const std::string file = fmt::format("{}__{}.dat", stem, c);
      WriteFileAtomic(plot_dir / file, DatFile(*r));
      series.push_back({c, file, ControllerColour(colour_of.at(c)), r});
    }
    DatColumns col;
    col.nq = first->log.nq;
    col.nc = first->log.num_chambers;
    for (const auto& s : series) {
      col.nq = std::min(col.nq, s.run->log.nq);
      col.nc = std::min(col.nc, s.run->log.num_chambers);
    }
    auto style = [](const Series& s, const char* extra = "") {
      return fmt::format("with lines lw 1.5 {} lc rgb {} title {}", extra, GnuplotQuote(s.colour),
                         GnuplotQuote(s.controller));
    };
    auto untitled = [](const Series& s, const char* extra) {
      return fmt::format("with lines lw 1.2 {} lc rgb {} notitle", extra, GnuplotQuote(s.colour));
    };
    const std::string where = fmt::format("{} on {}, {}", g.scenario, g.plant, SeedLabel(g));
    std::string gp;
    gp += "set datafile commentschars '#'\n";
    gp += "set grid\nset key outside right noenhanced\n";
    auto terminals = [&](const std::string& kind, const std::string& body, int w, int h) {
      if (options.png) {
        gp += fmt::format("set terminal pngcairo size {},{} noenhanced\nset output {}\n{}", w, h,
                          GnuplotQuote(stem + "_" + kind + ".png"), body);
      }
      if (options.svg) {
        gp += fmt::format("set terminal svg size {},{} noenhanced\nset output {}\n{}", w, h,
                          GnuplotQuote(stem + "_" + kind + ".svg"), body);
      }
    };
    const int w = options.width_px, h = options.height_px;
    std::string xy =
        fmt::format("set title {}\nset xlabel 'x (m)'\nset ylabel 'y (m)'\nset size ratio -1\n",
                    GnuplotQuote(where + ": tip path (xy)"));
    xy += "unset object\n";
    int obj = 1;
    for (const auto& ob : first->scenario.obstacles) {
      if (ob.shape == Obstacle::Shape::kSphere) {
        xy += fmt::format(
            "set object {} circle at {},{} size {} fc rgb 'gray' fs transparent solid 0.4 border "
            "lc rgb 'black'\n",
            obj++, ob.center.x(), ob.center.y(), ob.radius_m);
        continue;
      }
      // Other solids as filled outlines in the xy plane; a plate's hole (its second outline) is
      // cut out in white.
      const auto outlines = ObstacleOutlines(ob, 0, 1);
      for (std::size_t i = 0; i < outlines.size(); ++i) {
        std::string polygon;
        for (const Eigen::Vector3d& p : outlines[i])
          polygon += fmt::format("{} {},{}", polygon.empty() ? "from" : " to", p.x(), p.y());
        const bool hole = ob.shape == Obstacle::Shape::kPlateWithHole && i == 1;
        xy += fmt::format("set object {} polygon {} fc rgb '{}' fs {} border lc rgb 'black'\n",
                          obj++, polygon, hole ? "white" : "gray",
                          hole ? "solid 1.0" : "transparent solid 0.4");
      }
    }
    // Under everything: the part of the reference soft_mpc's joint set leaves reachable.
    std::string arc;
    for (const auto& s : series) {
      if (s.run->scenario.controller.type != "soft_mpc" || s.run->scenario.obstacles.empty()) continue;
      const std::string data = ReachableArc(s.run->scenario);
      if (data.empty()) break;
      const std::string file = fmt::format("{}__{}__reachable.dat", stem, s.controller);
      WriteFileAtomic(plot_dir / file, data);
      arc = fmt::format("{} using 1:2 with lines lw 7 lc rgb '#a000a000' title {}, ",
                        GnuplotQuote(file), GnuplotQuote("reachable in " + s.controller + "'s joint set"));
      break;
    }
    xy += fmt::format("plot {}{} using {}:{} with lines lw 2 dt 2 lc rgb 'black' title 'reference'",
                      arc, GnuplotQuote(series.front().file), DatColumns::kRefX, DatColumns::kRefY);
    for (const auto& s : series)
      xy += fmt::format(", {} using {}:{} {}", GnuplotQuote(s.file), DatColumns::kTipX,
                        DatColumns::kTipY, style(s));
    xy += "\nunset object\nset size noratio\n";
    terminals("xy", xy, w, h);

    auto over_time = [&](const std::string& title, const std::string& ylabel, int column) {
      std::string p = fmt::format("set title {}\nset xlabel 'time (s)'\nset ylabel {}\nplot ",
                                  GnuplotQuote(where + ": " + title), GnuplotQuote(ylabel));
      for (std::size_t i = 0; i < series.size(); ++i)
        p += fmt::format("{}{} using 1:{} {}", i ? ", " : "", GnuplotQuote(series[i].file), column,
                         style(series[i]));
      return p + "\n";
    };
    // The first metrics.skip_s are not scored: shaded, and said so.
    std::string err;
    const double skip_s = first->scenario.metrics_skip_s;
    if (skip_s > 0) {
      err += fmt::format(
          "set object 90 rect from 0, graph 0 to {}, graph 1 fc rgb '#e8e8e8' fs solid 1.0 "
          "noborder behind\nset label 90 'not scored (first {:g} s)' at {}, graph 0.96 left "
          "offset char 0.5,0 font ',9'\n",
          skip_s, skip_s, skip_s);
    }
    err += over_time("tracking error", "tracking error (mm)", DatColumns::kErrMm);
    if (skip_s > 0) err += "unset object 90\nunset label 90\n";
    terminals("error", err, w, h);

    std::string z = over_time("tip height", "z (m)", DatColumns::kTipZ);
    z.pop_back();
    z += fmt::format(", {} using 1:{} with lines lw 2 dt 2 lc rgb 'black' title 'reference'\n",
                     GnuplotQuote(series.front().file), DatColumns::kRefZ);
    terminals("z", z, w, h);

    // Chamber pressures: one panel per chamber, the limits as black lines.
    const double p_max_kpa = 1e-3 * first->p_max_pa;
    const int pcols = std::max(1, std::min(col.nc, 3));
    const int prows = std::max(1, (col.nc + pcols - 1) / pcols);
    // Multi-panel figures: panels placed by hand, one key panel across the bottom.
    auto key_entries = [&](const char* first_entry) {
      std::vector<std::string> e;
      if (*first_entry) e.push_back(first_entry);
      for (const auto& s : series)
        e.push_back(fmt::format("NaN with lines lw 1.5 lc rgb {} title {}", GnuplotQuote(s.colour),
                                GnuplotQuote(s.controller)));
      return e;
    };
    const int ph = h * prows / 2 + h / 3;
    const double pb = double(options.key_px) / ph, pt = double(options.title_px) / ph;
    std::string pr = fmt::format("set multiplot title {}\nunset key\nset xlabel 'time (s)'\n",
                                 GnuplotQuote(where + ": chamber pressures, commanded (solid) and "
                                                      "measured (dashed)"));
    pr += fmt::format("set ylabel 'pressure (kPa)'\nset yrange [{}:{}]\n", -0.05 * p_max_kpa,
                      1.1 * p_max_kpa);
    for (int j = 0; j < col.nc; ++j) {
      pr += GnuplotPanelAt(prows, pcols, j / pcols, j % pcols, pb, pt);
      pr += fmt::format("set title 'chamber {} (segment {})'\n", j, j / 3);
      pr += fmt::format(
          "plot {} with lines lw 1 dt 3 lc rgb 'black' notitle, {} with lines "
          "lw 1 dt 3 lc rgb 'black' notitle",
          p_max_kpa, 0);
      for (const auto& s : series) {
        pr += fmt::format(", {} using 1:{} {}", GnuplotQuote(s.file), col.p_cmd(j), style(s));
        pr += fmt::format(", {} using 1:{} {}", GnuplotQuote(s.file), col.p_meas(j),
                          untitled(s, "dt 2"));
      }
      pr += "\n";
    }
    std::vector<std::string> pkeys =
        key_entries("NaN with lines lw 1 dt 3 lc rgb 'black' title 'limits (0, p_max)'");
    pkeys.push_back("NaN with lines lw 1.5 lc rgb 'black' title 'commanded'");
    pkeys.push_back("NaN with lines lw 1.2 dt 2 lc rgb 'black' title 'measured'");
    pr += GnuplotKeyPanel(pb, pkeys);
    pr += "unset multiplot\n";
    terminals("pressure", pr, w * pcols / 2 + w / 2, ph);

    // q (top row) and q̇ (bottom row), one column per coordinate.
    const int qh = h * 4 / 3;
    const double qb = double(options.key_px) / qh, qt = double(options.title_px) / qh;
    std::string qp = fmt::format("set multiplot title {}\nunset key\nset xlabel 'time (s)'\n",
                                 GnuplotQuote(where + ": q and q̇"));
    for (int row = 0; row < 2; ++row) {
      for (int i = 0; i < col.nq; ++i) {
        const bool rate = row == 1;
        const std::string what = fmt::format("{}{} of section {}", rate ? "rate of " : "",
                                             i % 2 == 0 ? "θx" : "θy", i / 2);
        qp += GnuplotPanelAt(2, std::max(1, col.nq), row, i, qb, qt);
        qp += fmt::format("set title '{}{}: {}'\nset ylabel '{}'\n", rate ? "dq" : "q", i, what,
                          rate ? "rad/s" : "rad");
        qp += "plot ";
        for (std::size_t k = 0; k < series.size(); ++k)
          qp += fmt::format("{}{} using 1:{} {}", k ? ", " : "", GnuplotQuote(series[k].file),
                            rate ? col.dq(i) : col.q(i), style(series[k]));
        qp += "\n";
      }
    }
    qp += GnuplotKeyPanel(qb, key_entries(""));
    qp += "unset multiplot\n";
    terminals("q", qp, std::max(w, w * col.nq / 2), qh);

    // Solve time against each controller's own period.
    // Log scale: sub-millisecond solves and a 67 ms period on one axis.
    std::string sv = "set logscale y\nset format y '%g'\n" +
                     over_time("solve time against the control period (log scale)",
                               "time (ms)", DatColumns::kSolveMs);
    sv.pop_back();
    bool one_period = true;
    for (const auto& s : series)
      one_period = one_period && s.run->scenario.control_rate_hz ==
                                     series.front().run->scenario.control_rate_hz;
    if (one_period) {
      sv += fmt::format(", {} with lines lw 1.5 dt 4 lc rgb 'black' title 'control period'",
                        1e3 * first->scenario.control_period_s());
    } else {
      for (const auto& s : series)
        sv += fmt::format(", {} with lines lw 1.5 dt 4 lc rgb {} title {}",
                          1e3 * s.run->scenario.control_period_s(), GnuplotQuote(s.colour),
                          GnuplotQuote(s.controller + " period"));
    }
    sv += "\nunset logscale y\nset format y\n";
    terminals("solve", sv, w, h);

    gp += "unset output\n";
    const fs::path script = plot_dir / (stem + ".gp");
    WriteFileAtomic(script, gp);
    pool.Start(plot_dir, script.filename());
  }
  return pool.Finish(why);
}

std::string ArmStripFile(const std::string& scenario, const std::string& plant) {
  return PlotStem(scenario, plant) + "_arm.png";
}

bool WriteArmStrips(const std::vector<RunRecord>& runs, const fs::path& plot_dir,
                    const PlotOptions& options, std::vector<std::string>* notes,
                    std::string* why) {
  const std::map<std::string, int> colour_of = ControllerIndex(runs);
  for (const auto& g : GroupRuns(runs)) {
    std::vector<const RunRecord*> firsts;
    std::vector<std::string> colours;
    std::string problem;
    for (const auto& c : g.controllers) {
      const RunRecord* r = g.by_controller.at(c).front();
      try {
        RunArm(*r);
      } catch (const std::exception& e) {
        problem = e.what();
        break;
      }
      firsts.push_back(r);
      colours.push_back(ControllerColour(colour_of.at(c)));
    }
    const std::string where = fmt::format("{} on {}", g.scenario, g.plant);
    if (!problem.empty()) {
      notes->push_back(fmt::format("no arm strip for {}: {}", where, problem));
      continue;
    }
    ArmPictureOptions o = options.arm;
    o.gnuplot = options.gnuplot;
    if (!WriteArmStrip(firsts, colours, plot_dir / ArmStripFile(g.scenario, g.plant), o, why))
      return false;
  }
  return true;
}

namespace {

// The report written into stage.dir() and the stage committed.
ReportResult WriteReportInto(StagedRewrite& stage, const std::vector<RunRecord>& runs,
                             const ReportOptions& options) {
  const fs::path& out = stage.dir();
  ReportResult result;
  result.runs = static_cast<int>(runs.size());
  const auto& progress = options.plot.progress;
  if (progress) progress(fmt::format("report: {} runs read", runs.size()));
  WriteFileAtomic(out / "summary.csv", FormatSummaryCsv(runs));
  WriteFileAtomic(out / "summary.md", FormatSummaryMarkdown(runs));
  const std::vector<SweepPoint> sweep = SweepPoints(runs);
  if (!sweep.empty()) WriteFileAtomic(out / "sweep.csv", FormatSweepCsv(sweep));
  if (options.plots) {
    result.plots_ok = WritePlots(runs, out / "plots", options.plot, &result.plot_problem);
    if (result.plots_ok && options.plot.arm_strips && progress) progress("report: arm strips");
    if (result.plots_ok && options.plot.arm_strips)
      result.plots_ok = WriteArmStrips(runs, out / "plots", options.plot, &result.notes,
                                       &result.plot_problem);
    if (result.plots_ok)
      result.plots_ok = WriteSweepPlots(sweep, out / "plots", options.plot, &result.plot_problem);
  }
  WriteSummaryHtml(out, runs, options.claims_markdown, result.notes);
  // softmpc's record lists what the report wrote (a later --force would call it foreign).
  if (IsSoftmpcOutput(out)) {
    std::vector<std::string> written;
    for (const char* f : {"summary.csv", "summary.md", "summary.html", "sweep.csv"})
      if (fs::exists(out / f)) written.push_back(f);
    std::error_code ec;
    if (fs::is_directory(out / "plots", ec)) {
      written.push_back("plots/");
      for (const auto& e : TreeEntries(out / "plots")) written.push_back("plots/" + e);
    }
    RecordOutput(out, written);
  }
  stage.Commit();
  return result;
}

}  // namespace

ReportResult WriteReport(const fs::path& dir, const ReportOptions& options) {
  const std::vector<RunRecord> runs = LoadRuns(dir);
  if (runs.empty())
    throw std::runtime_error(fmt::format("{}: no finished runs to report", dir.string()));
  // Written into a staged copy of dir swapped in when complete: a kill leaves the old report or
  // the new, never summary.csv of the new runs beside summary.md of the old (plots/ copied, as
  // gnuplot rewrites its pictures in place).
  StagedRewrite stage(dir, {"plots"});
  try {
    return WriteReportInto(stage, runs, options);
  } catch (const fs::filesystem_error& e) {
    // Named by the output's own paths, not the staged copy's.
    auto shown = [&](const fs::path& p) {
      const std::string s = p.string(), from = stage.dir().string();
      if (!stage.staged() || s.rfind(from, 0) != 0) return s;
      if (s.size() <= from.size() + 1) return dir.string();
      return (dir / s.substr(from.size() + 1)).lexically_normal().string();
    };
    std::string what = e.what();
    const std::string lib = "filesystem error: ";
    if (what.rfind(lib, 0) == 0) what = what.substr(lib.size());
    if (const auto at = what.find(": " + e.code().message()); at != std::string::npos)
      what = what.substr(0, at);
    throw std::runtime_error(fmt::format("cannot write the report into '{}': {} '{}': {}",
                                         dir.string(), what, shown(e.path1()),
                                         e.code().message()));
  }
}

}  // namespace softmpc
