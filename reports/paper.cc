#include "reports/paper.h"

#include <fmt/core.h>

#include <cmath>
#include <map>
#include <set>

namespace softmpc {

const std::vector<PaperFigure>& PaperFigures() {
  static const std::vector<PaperFigure> figures = {
      {"circle", "config/suites/paper_circle.yaml",
       "circle tracking, robust MPC vs quasi-static at the same rate and period"},
      {"square", "config/suites/paper_square.yaml", "unreachable square at constant height"},
      {"obstacle", "config/suites/paper_obstacle.yaml", "circle with one obstacle (penalised MPC)"},
      {"two_obstacles", "config/suites/paper_two_obstacles.yaml",
       "circle with two sparse obstacles at 180 and 90 degrees"},
      {"faults", "config/suites/paper_faults.yaml",
       "circle under injected sensor, estimator and valve faults (issue 16)"},
  };
  return figures;
}

namespace {

// Mean of a metric over the runs of (controller, plant); NaN if none.
double MeanOf(const std::vector<RunRecord>& runs, const std::string& controller,
              const std::string& plant, double RunMetrics::*field) {
  double sum = 0;
  int n = 0;
  for (const auto& r : runs) {
    if (r.scenario.controller.name != controller || r.scenario.plant.name != plant) continue;
    sum += r.metrics.*field;
    ++n;
  }
  return n ? sum / n : NAN;
}

}  // namespace

std::vector<ClaimCheck> CheckClaims(const std::string& figure, const std::vector<RunRecord>& runs,
                                    const ClaimOptions& o) {
  std::vector<ClaimCheck> out;
  std::vector<std::string> plants, mpcs;
  auto add = [](std::vector<std::string>& v, const std::string& x) {
    if (std::find(v.begin(), v.end(), x) == v.end()) v.push_back(x);
  };
  for (const auto& r : runs) {
    add(plants, r.scenario.plant.name);
    const std::string& c = r.scenario.controller.name;
    if (c != o.baseline && c.find(o.mpc_marker) != std::string::npos) add(mpcs, c);
  }
  for (const auto& plant : plants) {
    for (const auto& mpc : mpcs) {
      if (figure == "circle") {
        ClaimCheck c{figure, plant,
                     fmt::format("{} RMSE <= {} x {} RMSE", mpc, o.rmse_ratio, o.baseline)};
        const double m = MeanOf(runs, mpc, plant, &RunMetrics::rmse_m);
        const double base = MeanOf(runs, o.baseline, plant, &RunMetrics::rmse_m);
        c.applicable = std::isfinite(m) && std::isfinite(base) && base > 0;
        c.value = c.applicable ? m / base : NAN;
        c.limit = o.rmse_ratio;
        c.pass = c.applicable && c.value <= c.limit;
        out.push_back(c);
      } else if (figure == "square") {
        ClaimCheck c{figure, plant,
                     fmt::format("{} corner overshoot <= {} m", mpc, o.corner_overshoot_m)};
        double worst = -INFINITY;  // every seed must pass: the worst one counts
        for (const auto& r : runs) {
          if (r.scenario.controller.name == mpc && r.scenario.plant.name == plant) {
            worst = std::max(worst, r.metrics.corner_overshoot_m);
          }
        }
        c.applicable = std::isfinite(worst);
        c.value = worst;
        c.limit = o.corner_overshoot_m;
        c.pass = c.applicable && c.value <= c.limit;
        out.push_back(c);
      }
    }
    if (figure == "faults") {
      // Every run complete, and every fault its scenario names active and counted in it.
      ClaimCheck done{figure, plant, "runs complete, no plant failure (all controllers)"};
      ClaimCheck counted{figure, plant,
                         "every injected fault active and counted in every run (runs short)"};
      int failures = 0, uncounted = 0;
      for (const auto& r : runs) {
        if (r.scenario.plant.name != plant) continue;
        failures += r.metrics.plant_failures;
        bool ok = r.faults.size() == r.scenario.faults.size() && !r.faults.empty();
        for (const auto& [type, steps] : r.faults) ok = ok && steps > 0;
        if (!ok) ++uncounted;
      }
      done.value = failures;
      done.pass = failures == 0;
      counted.value = uncounted;
      counted.pass = uncounted == 0;
      out.push_back(done);
      out.push_back(counted);
    }
    // Every figure: the applied commands never left the limits.
    ClaimCheck lim{figure, plant, "applied-command limit violations == 0 (all controllers)"};
    int violations = 0;
    for (const auto& r : runs) {
      if (r.scenario.plant.name == plant) violations += r.metrics.limit_violations;
    }
    lim.value = violations;
    lim.limit = 0;
    lim.pass = violations == 0;
    out.push_back(lim);
  }
  return out;
}

std::string FormatClaims(const std::vector<ClaimCheck>& claims) {
  std::string out;
  for (const auto& c : claims) {
    out += fmt::format("- **{}** {} on {}: {} (value {:.4g}, limit {:.4g})\n",
                       !c.applicable ? "N/A"
                       : c.pass      ? "PASS"
                                     : "FAIL",
                       c.figure, c.plant, c.claim, c.value, c.limit);
  }
  return out;
}

}  // namespace softmpc
