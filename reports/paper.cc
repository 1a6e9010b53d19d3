#include "reports/paper.h"

#include <fmt/core.h>

#include <cmath>
#include <map>
#include <set>

#include "controllers/reachability.h"
#include "experiments/reference.h"
#include "experiments/config_reader.h"
#include "plants/mismatch.h"
#include "plants/options.h"

namespace softmpc {

const std::vector<PaperFigure>& PaperFigures() {
  static const std::vector<PaperFigure> figures = {
      {"circle", "config/suites/paper_circle.yaml",
       "circle tracking, robust MPC vs quasi-static at the same rate and period"},
      {"square", "config/suites/paper_square.yaml", "unreachable square at constant height"},
      {"obstacle", "config/suites/paper_obstacle.yaml", "circle with one obstacle (penalised MPC)"},
      {"two_obstacles", "config/suites/paper_two_obstacles.yaml",
       "circle with two sparse obstacles at 180 and 90 degrees"},
      {"robustness", "config/suites/robustness.yaml",
       "the plant differing from the controller's model: offset-free MPC vs the paper's "
       "formulation vs quasi-static"},
      {"faults", "config/suites/paper_faults.yaml",
       "circle under injected sensor, estimator and valve faults"},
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

// The plant's arm of a run: the scenario's arm with the plant options' mismatch (the PCC arm
// also for the Bullet plant, which is not one: an approximation for the reachability check).
ArmModel PlantArmOf(const Scenario& s) {
  const ArmModel arm = ArmModel::FromYaml(s.arm_file);
  const nlohmann::json& o = s.plant.options;
  if (!o.contains("mismatch")) return arm;
  return PlantArmModel(arm, MismatchOptionsFromYaml(JsonToYaml(o["mismatch"]),
                                                    s.source + " (plant.options)"));
}

// robustness: per scenario and plant, claims on the offset-free MPCs (names containing the MPC
// marker, not ending in "_paper"), held to "stable and no worse than quasi-static" where the
// true plant cannot follow the reference statically below 90 % of p_max.
void RobustnessClaims(const std::vector<RunRecord>& runs, const ClaimOptions& o,
                      std::vector<ClaimCheck>* out) {
  std::vector<std::pair<std::string, std::string>> groups;
  for (const auto& r : runs) {
    const auto g = std::make_pair(r.scenario.name, r.scenario.plant.name);
    if (std::find(groups.begin(), groups.end(), g) == groups.end()) groups.push_back(g);
  }
  auto is_mpc = [&](const std::string& c) {
    return c != o.baseline && c.find(o.mpc_marker) != std::string::npos &&
           !(c.size() > 6 && c.compare(c.size() - 6, 6, "_paper") == 0);
  };
  for (const auto& [scenario, plant] : groups) {
    const RunRecord* any = nullptr;
    std::map<std::string, std::vector<const RunRecord*>> by;
    for (const auto& r : runs) {
      if (r.scenario.name != scenario || r.scenario.plant.name != plant) continue;
      any = &r;
      by[r.scenario.controller.name].push_back(&r);
    }
    auto mean = [&](const std::string& c, double RunMetrics::*f) {
      double sum = 0;
      int n = 0;
      for (const auto* r : by[c]) sum += r->metrics.*f, ++n;
      return n ? sum / n : NAN;
    };
    Reachability reach;
    bool reach_known = false;
    try {
      const Reference ref(any->scenario.reference);
      const double t0 = any->scenario.reference.start_s;
      const double t1 = std::min(ref.EndTime(), t0 + any->scenario.reference.period_s);
      reach = StaticReachability(PlantArmOf(any->scenario), [&](double t) { return ref.At(t); },
                                 t0, t1 > t0 ? t1 : t0);
      reach_known = true;
    } catch (const std::exception&) {
    }
    const bool reachable = reach_known && reach.Reachable(0.9);
    const std::string where =
        fmt::format("{} on {}", scenario, plant);
    const std::string tag =
        reach_known ? fmt::format("{} (static peak {:.0f} % of p_max)",
                                  reachable ? "reachable" : "NOT reachable", 100 * reach.peak_load)
                    : "reachability unknown";
    const double base = mean(o.baseline, &RunMetrics::rmse_m);
    std::string best;
    double best_rmse = INFINITY;
    for (const auto& [c, rs] : by) {
      if (!is_mpc(c)) continue;
      const double m = mean(c, &RunMetrics::rmse_m);
      if (m < best_rmse) best_rmse = m, best = c;
      ClaimCheck worse{"robustness", where,
                       fmt::format("{} RMSE <= {} RMSE [{}]", c, o.baseline, tag)};
      worse.applicable = std::isfinite(m) && std::isfinite(base) && base > 0;
      worse.value = worse.applicable ? m / base : NAN;
      worse.limit = 1.0;
      worse.pass = worse.applicable && worse.value <= worse.limit;
      out->push_back(worse);
      ClaimCheck path{"robustness", where, fmt::format("{} path_ratio <= {} [{}]", c,
                                                       o.max_path_ratio, tag)};
      path.value = mean(c, &RunMetrics::path_ratio);
      path.applicable = std::isfinite(path.value);
      path.limit = o.max_path_ratio;
      path.pass = path.applicable && path.value <= path.limit;
      out->push_back(path);
    }
    if (!reachable || best.empty()) continue;
    ClaimCheck abs{"robustness", where,
                   fmt::format("best MPC ({}) RMSE <= {} m [{}]", best, o.robust_rmse_m, tag)};
    abs.value = best_rmse;
    abs.limit = o.robust_rmse_m;
    abs.pass = best_rmse <= o.robust_rmse_m;
    out->push_back(abs);
    ClaimCheck half{"robustness", where,
                    fmt::format("best MPC ({}) RMSE <= {} x {} RMSE [{}]", best, o.rmse_ratio,
                                o.baseline, tag)};
    half.applicable = std::isfinite(base) && base > 0;
    half.value = half.applicable ? best_rmse / base : NAN;
    half.limit = o.rmse_ratio;
    half.pass = half.applicable && half.value <= half.limit;
    out->push_back(half);
  }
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
  if (figure == "robustness") RobustnessClaims(runs, o, &out);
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
      // Every run complete; every fault its scenario names active, counted and detected by the
      // loop's own checks; no detection that no fault explains.
      ClaimCheck done{figure, plant, "runs complete, no plant failure (all controllers)"};
      ClaimCheck counted{figure, plant,
                         "every injected fault active and counted in every run (runs short)"};
      ClaimCheck detected{figure, plant,
                          "every injected fault detected by the loop's checks (faults missed)"};
      ClaimCheck clean{figure, plant, "detections no fault explains == 0 (all controllers)"};
      int failures = 0, uncounted = 0, missed = 0;
      long false_detections = 0;
      for (const auto& r : runs) {
        if (r.scenario.plant.name != plant) continue;
        failures += r.metrics.plant_failures;
        bool ok = r.faults.size() == r.scenario.faults.size() && !r.faults.empty();
        for (const auto& f : r.faults) {
          ok = ok && f.active_steps > 0;
          if (f.detected_steps <= 0) ++missed;
        }
        if (!ok) ++uncounted;
        // A run without checks cannot show it raised no false alarm.
        false_detections += r.false_detections < 0 ? 1 : r.false_detections;
      }
      done.value = failures;
      done.pass = failures == 0;
      counted.value = uncounted;
      counted.pass = uncounted == 0;
      detected.value = missed;
      detected.limit = 0;
      detected.pass = missed == 0;
      clean.value = static_cast<double>(false_detections);
      clean.limit = 0;
      clean.pass = false_detections == 0;
      out.push_back(done);
      out.push_back(counted);
      out.push_back(detected);
      out.push_back(clean);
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
