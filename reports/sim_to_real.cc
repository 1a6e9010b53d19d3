#include "reports/sim_to_real.h"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <stdexcept>

#include "experiments/metrics.h"
#include "experiments/reference.h"
#include "reports/gnuplot.h"

namespace softmpc {
namespace {

constexpr double kMbarToPa = 100.0;

// |tip − ref| at each row of a run.
std::vector<std::pair<double, double>> ErrorTrace(const RunLog& log) {
  std::vector<std::pair<double, double>> e;
  for (const LogRow& r : log.rows) e.emplace_back(r.time_s, (r.tip - r.ref).norm());
  return e;
}

// Linear interpolation of a trace at t (NaN outside it).
double At(const std::vector<std::pair<double, double>>& trace, double t) {
  if (trace.empty() || t < trace.front().first || t > trace.back().first) return NAN;
  auto it = std::lower_bound(trace.begin(), trace.end(), t,
                             [](const auto& p, double x) { return p.first < x; });
  if (it == trace.begin()) return it->second;
  const auto& [t1, e1] = *it;
  const auto& [t0, e0] = *(it - 1);
  return t1 > t0 ? e0 + (e1 - e0) * (t - t0) / (t1 - t0) : e1;
}

std::string RealLogOf(const Scenario& s) {
  if (!s.initial_log.empty()) return s.initial_log;
  return {};
}

std::string Stem(const std::string& scenario) { return "sim_to_real_" + scenario; }

}  // namespace

RealRun LoadRealRun(const std::string& file, double skip_s) {
  RealRun r;
  r.file = file;
  const auto tip = ReadRecordedReference(file, "timestamp", {"x", "y", "z"});
  const auto ref = ReadRecordedReference(file, "timestamp", {"x_ref", "y_ref", "z_ref"});
  const auto p012 = ReadRecordedReference(file, "timestamp", {"p_0", "p_1", "p_2"});
  const auto p345 = ReadRecordedReference(file, "timestamp", {"p_3", "p_4", "p_5"});
  r.time_s = tip->time_s;
  r.tip_m = tip->points_m;
  r.ref_m = ref->points_m;
  const int n = static_cast<int>(r.time_s.size());
  r.p_cmd_pa.resize(n, 6);
  for (int k = 0; k < n; ++k) {
    r.p_cmd_pa.row(k).head(3) = kMbarToPa * p012->points_m[k].transpose();
    r.p_cmd_pa.row(k).tail(3) = kMbarToPa * p345->points_m[k].transpose();
  }
  double ss = 0;
  int count = 0;
  for (int k = 0; k < n; ++k) {
    if (r.time_s[k] < skip_s) continue;
    ss += (r.tip_m[k] - r.ref_m[k]).squaredNorm();
    ++count;
  }
  r.rmse_m = count ? std::sqrt(ss / count) : NAN;
  return r;
}

double BandRms(const std::vector<std::pair<double, double>>& trace, double t0, double t1,
               double lo_hz, double hi_hz, double fs_hz) {
  const int n = t1 > t0 ? static_cast<int>(std::floor((t1 - t0) * fs_hz)) + 1 : 0;
  if (n < 8) return NAN;
  std::vector<double> y(n), w(n);
  double mean = 0, ww = 0;
  for (int k = 0; k < n; ++k) {
    y[k] = At(trace, t0 + k / fs_hz);
    if (!std::isfinite(y[k])) return NAN;
    mean += y[k] / n;
  }
  for (int k = 0; k < n; ++k) {
    w[k] = 0.5 * (1 - std::cos(2 * M_PI * k / (n - 1)));
    y[k] = w[k] * (y[k] - mean);
    ww += w[k] * w[k];
  }
  // One-sided power of the bins in the band (a direct DFT: the band holds a few hundred bins).
  double power = 0;
  for (int m = 1; 2 * m < n; ++m) {
    const double f = m * fs_hz / n;
    if (f < lo_hz || f > hi_hz) continue;
    double re = 0, im = 0;
    for (int k = 0; k < n; ++k) {
      const double phase = 2 * M_PI * static_cast<double>(m) * k / n;
      re += y[k] * std::cos(phase);
      im -= y[k] * std::sin(phase);
    }
    power += 2 * (re * re + im * im);
  }
  return std::sqrt(power / (n * ww));
}

std::vector<SimToRealRow> SimToRealRows(const std::vector<RunRecord>& runs, double band_lo_hz,
                                        double band_hi_hz) {
  // (scenario, plant) in the order first seen.
  std::vector<std::pair<std::string, std::string>> keys;
  for (const auto& r : runs) {
    if (RealLogOf(r.scenario).empty()) continue;
    const std::pair<std::string, std::string> key{r.scenario.name, r.scenario.plant.name};
    if (std::find(keys.begin(), keys.end(), key) == keys.end()) keys.push_back(key);
  }
  std::map<std::string, RealRun> real;
  std::vector<SimToRealRow> rows;
  for (const auto& [scenario, plant] : keys) {
    SimToRealRow row;
    row.scenario = scenario;
    row.plant = plant;
    std::vector<std::vector<std::pair<double, double>>> traces;
    double skip = 0, end = INFINITY;
    for (const auto& r : runs) {
      if (r.scenario.name != scenario || r.scenario.plant.name != plant) continue;
      const std::string file = RealLogOf(r.scenario);
      if (!real.count(file)) real[file] = LoadRealRun(file, r.scenario.metrics_skip_s);
      row.real = real[file];
      skip = r.scenario.metrics_skip_s;
      row.rmse_m.push_back(r.metrics.rmse_m);
      traces.push_back(ErrorTrace(r.log));
      end = std::min(end, traces.back().empty() ? -INFINITY : traces.back().back().first);
    }
    row.median_rmse_m = Percentile(row.rmse_m, 0.5);
    std::vector<std::pair<double, double>> real_trace;
    for (std::size_t k = 0; k < row.real.time_s.size(); ++k)
      real_trace.emplace_back(row.real.time_s[k], (row.real.tip_m[k] - row.real.ref_m[k]).norm());
    const double t1 = std::min(end, real_trace.empty() ? -INFINITY : real_trace.back().first);
    row.band_lo_hz = band_lo_hz;
    row.band_hi_hz = band_hi_hz;
    row.real_fast_m = BandRms(real_trace, skip, t1, band_lo_hz, band_hi_hz);
    for (const auto& tr : traces)
      row.fast_m.push_back(BandRms(tr, skip, t1, band_lo_hz, band_hi_hz));
    row.median_fast_m = Percentile(row.fast_m, 0.5);
    int inside = 0;
    for (std::size_t k = 0; k < row.real.time_s.size(); ++k) {
      const double t = row.real.time_s[k];
      if (t < skip || t > end || traces.size() < 2) continue;
      double lo = INFINITY, hi = -INFINITY;
      for (const auto& tr : traces) {
        const double e = At(tr, t);
        lo = std::min(lo, e);
        hi = std::max(hi, e);
      }
      const double e_real = (row.real.tip_m[k] - row.real.ref_m[k]).norm();
      ++row.samples;
      inside += e_real >= lo && e_real <= hi;
    }
    row.inside_fraction = row.samples ? static_cast<double>(inside) / row.samples : NAN;
    rows.push_back(std::move(row));
  }
  return rows;
}

std::vector<std::pair<std::string, double>> FastRatioGeometricMeans(
    const std::vector<SimToRealRow>& rows) {
  std::vector<std::pair<std::string, double>> means;
  std::vector<int> count;
  for (const SimToRealRow& r : rows) {
    auto it = std::find_if(means.begin(), means.end(),
                           [&](const auto& m) { return m.first == r.plant; });
    if (it == means.end()) {
      means.emplace_back(r.plant, 0.0);
      count.push_back(0);
      it = means.end() - 1;
    }
    const double ratio = r.median_fast_m / r.real_fast_m;
    it->second += std::isfinite(ratio) && ratio > 0 ? std::log(ratio) : NAN;
    ++count[it - means.begin()];
  }
  for (std::size_t i = 0; i < means.size(); ++i)
    means[i].second = std::exp(means[i].second / count[i]);
  return means;
}

std::string FormatSimToReal(const std::vector<SimToRealRow>& rows) {
  const double lo = rows.empty() ? 0 : rows.front().band_lo_hz;
  const double hi = rows.empty() ? 0 : rows.front().band_hi_hz;
  std::string md = fmt::format(
      "\nThe real runs beside their replays: tip RMS after the first second (mm); the plant's "
      "median [min, max] over its seeds, its ratio to the real run, and the share of the real "
      "run's samples whose error lies inside the seeds' spread; the error's fast part (its RMS "
      "between {:g} and {:g} Hz, mm): the real run's, the seeds' median and its ratio\n\n"
      "| log | plant | real | replays | ratio | inside spread | fast real | fast replays | "
      "fast ratio |\n|---|---|---:|---:|---:|---:|---:|---:|---:|\n",
      lo, hi);
  for (const auto& r : rows) {
    const auto [lo, hi] = std::minmax_element(r.rmse_m.begin(), r.rmse_m.end());
    md += fmt::format(
        "| {} | {} | {:.1f} | {:.1f} [{:.1f}, {:.1f}] | {:.2f} | {} | {:.1f} | {:.1f} | {:.2f} |\n",
        std::filesystem::path(r.real.file).filename().string(), r.plant, 1e3 * r.real.rmse_m,
        1e3 * r.median_rmse_m, 1e3 * *lo, 1e3 * *hi, r.median_rmse_m / r.real.rmse_m,
        std::isnan(r.inside_fraction) ? std::string("—")
                                      : fmt::format("{:.0f} %", 100 * r.inside_fraction),
        1e3 * r.real_fast_m, 1e3 * r.median_fast_m, r.median_fast_m / r.real_fast_m);
  }
  return md;
}

bool WriteSimToRealPlots(const std::filesystem::path& dir, const std::vector<RunRecord>& runs,
                         const std::string& gnuplot, std::string* why) {
  namespace fs = std::filesystem;
  const fs::path plots = dir / "plots";
  fs::create_directories(plots);
  std::vector<std::string> scenarios;
  for (const auto& r : runs)
    if (!RealLogOf(r.scenario).empty() &&
        std::find(scenarios.begin(), scenarios.end(), r.scenario.name) == scenarios.end())
      scenarios.push_back(r.scenario.name);
  for (const std::string& scenario : scenarios) {
    const std::string stem = Stem(scenario);
    const RunRecord* first = nullptr;
    for (const auto& r : runs)
      if (r.scenario.name == scenario && !first) first = &r;
    const RealRun real = LoadRealRun(RealLogOf(first->scenario), first->scenario.metrics_skip_s);
    // Data: one CSV per series, so that gnuplot draws each as its own curve.
    std::vector<std::pair<std::string, std::string>> series;  // (file, title)
    {
      std::ofstream f(plots / (stem + "_real.csv"));
      f << "time_s,err_m,tip_x_m,tip_y_m,ref_x_m,ref_y_m";
      for (int j = 0; j < 6; ++j) f << ",p_cmd" << j << "_Pa";
      f << "\n";
      for (std::size_t k = 0; k < real.time_s.size(); ++k) {
        f << fmt::format("{},{},{},{},{},{}", real.time_s[k],
                         (real.tip_m[k] - real.ref_m[k]).norm(), real.tip_m[k].x(),
                         real.tip_m[k].y(), real.ref_m[k].x(), real.ref_m[k].y());
        for (int j = 0; j < 6; ++j) f << "," << real.p_cmd_pa(k, j);
        f << "\n";
      }
    }
    std::vector<std::string> plants;
    std::map<std::string, const RunRecord*> first_of_plant;
    for (const auto& r : runs) {
      if (r.scenario.name != scenario) continue;
      const std::string& plant = r.scenario.plant.name;
      if (!first_of_plant.count(plant)) {
        first_of_plant[plant] = &r;
        plants.push_back(plant);
      }
      const std::string file = stem + "_" + r.id + ".csv";
      std::ofstream f(plots / file);
      f << "time_s,err_m,tip_x_m,tip_y_m";
      for (int j = 0; j < r.log.num_chambers; ++j) f << ",p_cmd" << j << "_Pa";
      f << "\n";
      for (const LogRow& row : r.log.rows) {
        f << fmt::format("{},{},{},{}", row.time_s, (row.tip - row.ref).norm(), row.tip.x(),
                         row.tip.y());
        for (int j = 0; j < row.p_cmd.size(); ++j) f << "," << row.p_cmd[j];
        f << "\n";
      }
      series.emplace_back(file, plant + " seed " + std::to_string(r.scenario.seed));
    }
    auto colour = [&](const std::string& title) {
      for (std::size_t i = 0; i < plants.size(); ++i)
        if (title.rfind(plants[i] + " ", 0) == 0) return ControllerColour(static_cast<int>(i) + 1);
      return ControllerColour(0);
    };
    std::string gp =
        "set datafile separator ','\nset key outside bottom center horizontal\n"
        "set grid\nset terminal pngcairo size 1000,650 noenhanced\n";
    // Error over time.
    gp += fmt::format(
        "set output {}\nset title {}\nset xlabel 'time (s)'\nset ylabel 'tip error (mm)'\n",
        GnuplotQuote(stem + "_error.png"),
        GnuplotQuote(scenario + ": tip error, the real run and its replays"));
    gp += "plot " + GnuplotQuote(stem + "_real.csv") +
          " using 1:($2*1000) with lines lw 3 lc rgb 'black' title 'real run'";
    std::map<std::string, bool> titled;
    for (const auto& [file, title] : series) {
      const std::string plant = title.substr(0, title.rfind(" seed "));
      gp += ", " + GnuplotQuote(file) + " using 1:($2*1000) with lines lw 1 lc rgb " +
            GnuplotQuote(colour(title)) + " title " + GnuplotQuote(titled[plant] ? "" : plant);
      titled[plant] = true;
    }
    gp += "\n";
    // Tip path.
    titled.clear();
    gp += fmt::format(
        "set output {}\nset title {}\nset xlabel 'x (m)'\nset ylabel 'y (m)'\n"
        "set size ratio -1\n",
        GnuplotQuote(stem + "_xy.png"), GnuplotQuote(scenario + ": tip path seen from above"));
    gp += "plot " + GnuplotQuote(stem + "_real.csv") +
          " using 5:6 with lines lw 2 dt 2 lc rgb 'grey50' title 'reference', " +
          GnuplotQuote(stem + "_real.csv") +
          " using 3:4 with lines lw 3 lc rgb 'black' title 'real run'";
    for (const auto& [file, title] : series) {
      const std::string plant = title.substr(0, title.rfind(" seed "));
      gp += ", " + GnuplotQuote(file) + " using 3:4 with lines lw 1 lc rgb " +
            GnuplotQuote(colour(title)) + " title " + GnuplotQuote(titled[plant] ? "" : plant);
      titled[plant] = true;
    }
    gp += "\nset size noratio\n";
    // Commanded pressures: the real run and each plant's first run, chamber by chamber.
    gp += fmt::format(
        "set output {}\nset terminal pngcairo size 1000,900 noenhanced\n"
        "set multiplot layout 3,2 title {}\nset key off\n",
        GnuplotQuote(stem + "_pressures.png"),
        GnuplotQuote(scenario + ": commanded chamber pressures (kPa): real run "
                                "(black) and the first run of each plant"));
    for (int j = 0; j < 6; ++j) {
      gp += fmt::format("set title 'chamber {}'\nset xlabel 'time (s)'\nset ylabel 'kPa'\n", j);
      gp += "plot " + GnuplotQuote(stem + "_real.csv") +
            fmt::format(" using 1:(${}/1000) with lines lw 2 lc rgb 'black'", 7 + j);
      for (const std::string& plant : plants) {
        const RunRecord* r = first_of_plant[plant];
        gp += ", " + GnuplotQuote(stem + "_" + r->id + ".csv") +
              fmt::format(" using 1:(${}/1000) with lines lw 1 lc rgb {}", 5 + j,
                          GnuplotQuote(colour(plant + " ")));
      }
      gp += "\n";
    }
    gp += "unset multiplot\n";
    std::ofstream(plots / (stem + ".gp")) << gp;
    if (!RunGnuplot(gnuplot, plots, stem + ".gp", why)) return false;
  }
  return true;
}

}  // namespace softmpc
