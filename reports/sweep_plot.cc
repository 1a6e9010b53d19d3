#include "reports/sweep_plot.h"

#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <sstream>
#include <vector>
#include <utility>
#include <cmath>
#include <tuple>

#include "experiments/output.h"
#include "reports/gnuplot.h"

namespace softmpc {

namespace fs = std::filesystem;

namespace {

// Position of s in order, appended if new.
int Rank(std::vector<std::string>* order, const std::string& s) {
  auto it = std::find(order->begin(), order->end(), s);
  if (it != order->end()) return static_cast<int>(it - order->begin());
  order->push_back(s);
  return static_cast<int>(order->size()) - 1;
}

}  // namespace

std::vector<SweepPoint> SweepPoints(const std::vector<RunRecord>& runs) {
  std::vector<std::string> sweeps, scenarios, plants, controllers;
  // (sweep, scenario, plant, controller ranks, value) → accumulated point.
  std::map<std::tuple<int, int, int, int, double>, SweepPoint> acc;
  for (const RunRecord& r : runs) {
    const Scenario& s = r.scenario;
    // Controllers ranked over every run, as the report's other plots colour them.
    const int controller = Rank(&controllers, s.controller.name);
    if (s.sweep_name.empty()) continue;
    const auto key = std::make_tuple(Rank(&sweeps, s.sweep_name), Rank(&scenarios, s.name),
                                     Rank(&plants, s.plant.name), controller, s.sweep_value);
    SweepPoint& p = acc[key];
    p.sweep = s.sweep_name, p.scenario = s.name, p.plant = s.plant.name;
    p.controller = s.controller.name, p.value = s.sweep_value, p.colour_index = controller;
    ++p.seeds;
    p.rmse_m += r.metrics.rmse_m;
    p.max_err_m += r.metrics.max_err_m;
    p.solve_ms_p99 += r.metrics.solve_ms_p99;
    p.deadline_misses += r.metrics.deadline_misses;
    p.fallbacks += r.metrics.fallbacks;
  }
  std::vector<SweepPoint> out;
  for (auto& [key, p] : acc) {
    p.rmse_m /= p.seeds, p.max_err_m /= p.seeds, p.solve_ms_p99 /= p.seeds;
    out.push_back(p);
  }
  return out;
}

std::string FormatSweepCsv(const std::vector<SweepPoint>& points) {
  std::ostringstream s;
  s << "sweep,value,scenario,plant,controller,seeds,rmse_m,max_err_m,solve_ms_p99,"
       "deadline_misses,fallbacks\n";
  for (const SweepPoint& p : points) {
    s << fmt::format("{},{:.10g},{},{},{},{},{:.10g},{:.10g},{:.10g},{},{}\n", p.sweep, p.value,
                     p.scenario, p.plant, p.controller, p.seeds, p.rmse_m, p.max_err_m,
                     p.solve_ms_p99, p.deadline_misses, p.fallbacks);
  }
  return s.str();
}

std::string SweepAxisLabel(const std::string& key) {
  static const std::vector<std::pair<std::string, std::string>> units = {
      {"_hz", "Hz"}, {"_s", "s"}, {"_ms", "ms"}, {"_m", "m"}, {"_mm", "mm"}, {"_pa", "Pa"},
      {"_rad", "rad"}};
  std::string words = key, unit;
  for (const auto& [suffix, name] : units) {
    if (words.size() > suffix.size() &&
        words.compare(words.size() - suffix.size(), suffix.size(), suffix) == 0) {
      words.resize(words.size() - suffix.size());
      unit = name;
      break;
    }
  }
  std::replace(words.begin(), words.end(), '_', ' ');
  std::replace(words.begin(), words.end(), '.', ' ');
  return unit.empty() ? words : words + " (" + unit + ")";
}

bool WriteSweepPlots(const std::vector<SweepPoint>& points, const fs::path& plot_dir,
                     const PlotOptions& options, std::string* why) {
  if (points.empty()) return true;
  fs::create_directories(plot_dir);
  bool ok = true;
  // One figure pair per (sweep, scenario, plant); the points are sorted by those, then by
  // controller, then by value.
  for (std::size_t begin = 0; begin < points.size();) {
    std::size_t end = begin;
    while (end < points.size() && points[end].sweep == points[begin].sweep &&
           points[end].scenario == points[begin].scenario &&
           points[end].plant == points[begin].plant)
      ++end;
    const SweepPoint& first = points[begin];
    const std::string stem = fmt::format("sweep_{}__{}", first.scenario, first.plant);
    std::ostringstream dat;
    std::vector<const SweepPoint*> controllers;  // the first point of each controller's block
    for (std::size_t i = begin; i < end; ++i) {
      if (i > begin && points[i].controller != points[i - 1].controller) dat << "\n\n";
      if (controllers.empty() || controllers.back()->controller != points[i].controller)
        controllers.push_back(&points[i]);
      dat << fmt::format("{:.10g} {:.10g} {:.10g}\n", points[i].value, points[i].rmse_m * 1e3,
                         points[i].solve_ms_p99);
    }
    WriteFileAtomic(plot_dir / (stem + ".dat"), dat.str());
    // The log axis labelled at 1, 2 and 5 of every decade the values span (gnuplot labels only
    // the decades themselves).
    auto log_tics = [&](bool rmse) {
      double lo = INFINITY, hi = 0;
      for (std::size_t i = begin; i < end; ++i) {
        const double v = rmse ? points[i].rmse_m * 1e3 : points[i].solve_ms_p99;
        if (std::isfinite(v) && v > 0) lo = std::min(lo, v), hi = std::max(hi, v);
      }
      if (!(hi > 0)) return std::string();
      std::string tics;
      for (int d = static_cast<int>(std::floor(std::log10(lo))); d <= std::ceil(std::log10(hi)); ++d)
        for (double m : {1.0, 2.0, 5.0})
          tics += fmt::format("{}{:g}", tics.empty() ? "" : ", ", m * std::pow(10.0, d));
      return "set ytics (" + tics + ")\nset mytics 10\n";
    };
    for (const auto& [what, column, label] :
         {std::make_tuple(std::string("rmse"), 2, std::string("tracking RMSE (mm)")),
          std::make_tuple(std::string("solve"), 3, std::string("solve time p99 (ms)"))}) {
      std::ostringstream gp;
      std::vector<std::pair<std::string, std::string>> terminals;
      if (options.png) terminals.emplace_back("pngcairo size 800,500 noenhanced", "png");
      if (options.svg) terminals.emplace_back("svg size 800,500 noenhanced", "svg");
      for (const auto& [terminal, ext] : terminals) {
        gp << "set terminal " << terminal << "\n";
        gp << "set output " << GnuplotQuote(fmt::format("{}_{}.{}", stem, what, ext)) << "\n";
        gp << "set title " << GnuplotQuote(fmt::format("{} against {} ({}, {})", label,
                                                        first.sweep, first.scenario, first.plant))
           << "\nset xlabel " << GnuplotQuote(SweepAxisLabel(first.sweep)) << "\nset ylabel "
           << GnuplotQuote(label + " (log scale)")
           // Logarithmic: a failing point (100 mm, 100 ms) beside sub-mm, sub-ms ones.
           << "\nset grid\nset key outside right\nset logscale y\n"
           << log_tics(what == "rmse");
        gp << "plot ";
        for (std::size_t c = 0; c < controllers.size(); ++c) {
          gp << (c ? ", " : "") << GnuplotQuote(stem + ".dat") << " index " << c << " using 1:"
             << column << " with linespoints pt 7 lw 2 lc rgb "
             << GnuplotQuote(ControllerColour(controllers[c]->colour_index)) << " title "
             << GnuplotQuote(controllers[c]->controller);
        }
        gp << "\nunset output\n";
      }
      const fs::path script = plot_dir / fmt::format("{}_{}.gp", stem, what);
      WriteFileAtomic(script, gp.str());
      std::string problem;
      if (!terminals.empty() && !RunGnuplot(options.gnuplot, plot_dir, script.filename(), &problem)) {
        ok = false;
        if (why && why->empty()) *why = problem;
      }
    }
    begin = end;
  }
  return ok;
}

}  // namespace softmpc
