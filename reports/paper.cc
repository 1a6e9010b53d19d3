#include "reports/paper.h"

#include <fmt/core.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <tuple>

#include "common/json_reader.h"
#include "controllers/reachability.h"
#include "experiments/reference.h"
#include "plants/mismatch.h"
#include "reports/html.h"
#include "experiments/output.h"
#include "reports/learned.h"
#include "reports/sim_to_real.h"
#include "plants/options.h"
#include "reports/sweep_plot.h"

namespace softmpc {

const std::vector<PaperFigure>& PaperFigures() {
  static const std::vector<PaperFigure> figures = {
      {"circle", "config/suites/paper_circle.yaml",
       "circle tracking, robust MPC vs quasi-static at the same rate and period"},
      {"square", "config/suites/paper_square.yaml", "unreachable square at constant height"},
      {"obstacle", "config/suites/paper_obstacle.yaml", "circle with one obstacle (penalised MPC)"},
      {"two_obstacles", "config/suites/paper_two_obstacles.yaml",
       "circle with two sparse obstacles at 180 and 90 degrees"},
      {"narrow_hole", "config/suites/paper_narrow_hole.yaml",
       "the arm through a 3 cm hole in a plate, the tip on a 5 cm circle below: soft MPC on the "
       "joint set vs the penalised and the unconstrained MPC"},
      {"robustness", "config/suites/robustness.yaml",
       "the plant differing from the controller's model: offset-free MPC vs the paper's "
       "formulation vs quasi-static"},
      {"faults", "config/suites/paper_faults.yaml",
       "circle under injected sensor, estimator and valve faults"},
      {"lap_time", "config/suites/sweep_lap_time.yaml",
       "circle RMSE against the lap period: MPCs vs quasi-static"},
      {"rate", "config/suites/sweep_rate.yaml",
       "circle RMSE against the control rate at a fixed 0.5 s preview"},
      {"horizon", "config/suites/sweep_horizon.yaml",
       "circle RMSE and solve time against the horizon at 15 Hz"},
      {"sim_to_real", "config/suites/paper_sim_to_real.yaml",
       "the lab's real runs held out of the twin's fit, replayed on the twin by the paper's MPC as "
       "the lab ran it"},
      {"twin_damping", "config/suites/paper_twin_damping.yaml",
       "the fit of the twin's damping in closed loop: the lab's MPC replaying the fit logs on the "
       "twin with its damping scaled over a grid"},
      {"twin", "config/suites/paper_twin.yaml",
       "our controllers on the twin of the real arm, each with the nominal or the identified "
       "model: the paper circle and the lab's held-out references"},
      {"baselines_twin", "config/suites/paper_baselines_twin.yaml",
       "the paper's 50 Hz claim on the twin of the real arm: the MPCs at 50 Hz against the lab's "
       "osc and inverse_dynamics"},
      {"learned", "config/suites/paper_learned.yaml",
       "the physics MPC, the physics MPC with a learned residual, the Koopman MPC and quasi-static "
       "on the circle and the square, each learned model fitted on excitation runs of its plant"},
      {"underactuated", "config/suites/paper_underactuated.yaml",
       "an arm of 2 PCC sections per segment (8 coordinates, 6 chambers): its own model vs the "
       "one-section model"},
  };
  return figures;
}

namespace {

bool EndsWith(const std::string& s, const std::string& suffix) {
  return !suffix.empty() && s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// A claim "value <= limit", applicable when the value is finite.
ClaimCheck AtMost(const std::string& figure, const std::string& plant, std::string claim,
                  double value, double limit) {
  ClaimCheck c{figure, plant, std::move(claim)};
  c.value = value;
  c.applicable = std::isfinite(value);
  c.limit = limit;
  c.pass = c.applicable && c.value <= c.limit;
  return c;
}

// A claim "m / base <= limit", applicable when both are finite and base > 0.
ClaimCheck RatioAtMost(const std::string& figure, const std::string& plant, std::string claim,
                       double m, double base, double limit) {
  ClaimCheck c{figure, plant, std::move(claim)};
  c.applicable = std::isfinite(m) && std::isfinite(base) && base > 0;
  c.value = c.applicable ? m / base : NAN;
  c.limit = limit;
  c.pass = c.applicable && c.value <= c.limit;
  return c;
}

// Mean of a metric over the runs of (scenario, controller, plant), any scenario when it is
// empty; NaN if none.
double MeanIn(const std::vector<RunRecord>& runs, const std::string& scenario,
              const std::string& controller, const std::string& plant, double RunMetrics::*field) {
  double sum = 0;
  int n = 0;
  for (const auto& r : runs) {
    if ((!scenario.empty() && r.scenario.name != scenario) ||
        r.scenario.controller.name != controller || r.scenario.plant.name != plant)
      continue;
    sum += r.metrics.*field;
    ++n;
  }
  return n ? sum / n : NAN;
}

double MeanOf(const std::vector<RunRecord>& runs, const std::string& controller,
              const std::string& plant, double RunMetrics::*field) {
  return MeanIn(runs, "", controller, plant, field);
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
           !EndsWith(c, "_paper");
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
      out->push_back(RatioAtMost("robustness", where,
                                 fmt::format("{} RMSE <= {} RMSE [{}]", c, o.baseline, tag), m,
                                 base, 1.0));
      out->push_back(AtMost("robustness", where,
                            fmt::format("{} path_ratio <= {} [{}]", c, o.max_path_ratio, tag),
                            mean(c, &RunMetrics::path_ratio), o.max_path_ratio));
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


bool IsMpc(const std::string& c, const ClaimOptions& o) {
  return c != o.baseline && c.find(o.mpc_marker) != std::string::npos;
}

// A sweep's curves: (plant, controller) in order of first appearance, points by ascending value.
struct Curve {
  std::string plant, controller;
  std::vector<SweepPoint> points;
};

std::vector<Curve> CurvesOf(const std::vector<RunRecord>& runs) {
  std::vector<Curve> out;
  for (const SweepPoint& p : SweepPoints(runs)) {
    auto it = std::find_if(out.begin(), out.end(), [&](const Curve& c) {
      return c.plant == p.plant && c.controller == p.controller;
    });
    if (it == out.end()) it = out.insert(out.end(), Curve{p.plant, p.controller, {}});
    it->points.push_back(p);
  }
  for (auto& c : out) {
    std::stable_sort(c.points.begin(), c.points.end(),
                     [](const SweepPoint& a, const SweepPoint& b) { return a.value < b.value; });
  }
  return out;
}

const SweepPoint* PointAt(const Curve* c, double value) {
  if (c == nullptr) return nullptr;
  for (const auto& p : c->points)
    if (std::abs(p.value - value) <= 1e-9 * std::max(1.0, std::abs(value))) return &p;
  return nullptr;
}

const Curve* CurveOf(const std::vector<Curve>& curves, const std::string& plant,
                     const std::string& controller) {
  for (const auto& c : curves)
    if (c.plant == plant && c.controller == controller) return &c;
  return nullptr;
}

// The sweeps' claims, per MPC curve (see paper.h).
void SweepClaims(const std::string& figure, const std::vector<RunRecord>& runs,
                 const ClaimOptions& o, std::vector<ClaimCheck>* out) {
  const std::vector<Curve> curves = CurvesOf(runs);
  for (const Curve& curve : curves) {
    if (!IsMpc(curve.controller, o)) continue;
    if (figure == "lap_time") {
      const double t = o.lap_period_s;
      ClaimCheck c{figure, curve.plant,
                   fmt::format("{} RMSE at lap {:g} s <= {} RMSE at lap {:g} s", curve.controller,
                               t, o.baseline, 2 * t)};
      const SweepPoint* mpc = PointAt(&curve, t);
      const SweepPoint* base = PointAt(CurveOf(curves, curve.plant, o.baseline), 2 * t);
      c.applicable = mpc != nullptr && base != nullptr && base->rmse_m > 0;
      c.value = c.applicable ? mpc->rmse_m / base->rmse_m : NAN;
      c.limit = 1;
      c.pass = c.applicable && c.value <= c.limit;
      out->push_back(c);
    } else if (figure == "rate") {
      ClaimCheck c{figure, curve.plant,
                   fmt::format("{} RMSE ratio between consecutive rates up to {:g} Hz <= {:g}",
                               curve.controller, o.max_rate_hz, o.rate_rmse_growth)};
      double worst = -INFINITY;
      for (std::size_t i = 1; i < curve.points.size(); ++i) {
        if (curve.points[i].value > o.max_rate_hz * (1 + 1e-12)) break;
        worst = std::max(worst, curve.points[i].rmse_m / curve.points[i - 1].rmse_m);
      }
      c.applicable = std::isfinite(worst);
      c.value = c.applicable ? worst : NAN;
      c.limit = o.rate_rmse_growth;
      c.pass = c.applicable && c.value <= c.limit;
      out->push_back(c);
      // Every rate on time, 100 Hz included: the dead time out of the QP's state keeps the step
      // inside the period (docs/solver.md).
      ClaimCheck d{figure, curve.plant,
                   fmt::format("{} deadline misses == 0 at every rate", curve.controller)};
      long misses = 0;
      for (const auto& p : curve.points) misses += p.deadline_misses;
      d.value = static_cast<double>(misses);
      d.limit = 0;
      d.pass = misses == 0;
      out->push_back(d);
    } else if (figure == "horizon") {
      ClaimCheck c{figure, curve.plant,
                   fmt::format("{} deadline misses == 0 at every horizon", curve.controller)};
      long misses = 0;
      for (const auto& p : curve.points) misses += p.deadline_misses;
      c.value = static_cast<double>(misses);
      c.limit = 0;
      c.pass = misses == 0;
      out->push_back(c);
    }
  }
}

// underactuated: every MPC with the underactuated model within ½ quasi-static's RMSE (same
// scenario and plant).
void UnderactuatedClaims(const std::vector<RunRecord>& runs, const ClaimOptions& o,
                         std::vector<ClaimCheck>* out) {
  std::vector<std::pair<std::string, std::string>> seen;  // (plant, controller)
  for (const auto& r : runs) {
    const auto key = std::make_pair(r.scenario.plant.name, r.scenario.controller.name);
    if (r.scenario.name != o.underactuated_scenario || !IsMpc(key.second, o) ||
        std::find(seen.begin(), seen.end(), key) != seen.end())
      continue;
    seen.push_back(key);
    const auto& [plant, mpc] = key;
    const double m = MeanIn(runs, o.underactuated_scenario, mpc, plant, &RunMetrics::rmse_m);
    const double base =
        MeanIn(runs, o.underactuated_scenario, o.baseline, plant, &RunMetrics::rmse_m);
    const ClaimCheck c = RatioAtMost(
        "underactuated", plant,
        fmt::format("{} ({}) RMSE <= {} x {} RMSE", mpc, o.underactuated_scenario, o.rmse_ratio,
                    o.baseline),
        m, base, o.rmse_ratio);
    out->push_back(c);
  }
}

// The runs of a figure on one plant, with each controller's worst seed by the obstacle
// measures: most contact rows (Bullet), least whole-arm clearance (CVODE); NaN when absent.
struct PlantRuns {
  std::string plant;
  bool bullet = false;
  std::vector<const RunRecord*> runs;

  bool Present(const std::string& c) const {
    for (const auto* r : runs)
      if (r->scenario.controller.name == c) return true;
    return false;
  }
  double Worst(const std::string& c) const {
    double v = NAN;
    for (const auto* r : runs) {
      if (r->scenario.controller.name != c) continue;
      const double x = bullet ? r->metrics.contacts : r->metrics.min_arm_clearance_m;
      v = std::isnan(v) ? x : bullet ? std::max(v, x) : std::min(v, x);
    }
    return v;
  }
  /// c keeps the whole arm out of the obstacles (`what`): no contact rows / clearance ≥ 0.
  ClaimCheck KeepsOut(const std::string& figure, const std::string& c, const std::string& what) const {
    ClaimCheck k{figure, plant,
                 bullet ? fmt::format("{} keeps the arm out of {}: contact rows == 0", c, what)
                        : fmt::format("{} whole-arm clearance from {} >= 0 m (worst seed)", c, what)};
    k.value = Worst(c);
    k.applicable = std::isfinite(k.value);
    k.limit = 0;
    k.pass = k.applicable && (bullet ? k.value == 0 : k.value >= 0);
    return k;
  }
  /// c, without obstacle terms, does not: contact rows > 0 / clearance < 0 (else the figure
  /// shows nothing).
  ClaimCheck Enters(const std::string& figure, const std::string& c, const std::string& what) const {
    ClaimCheck e{figure, plant,
                 bullet ? fmt::format("{} (no obstacle terms) touches {}: contact rows > 0", c, what)
                        : fmt::format("{} (no obstacle terms) enters {}: whole-arm clearance < 0 m",
                                      c, what)};
    e.value = Worst(c);
    e.applicable = std::isfinite(e.value);
    e.limit = 0;
    e.pass = e.applicable && (bullet ? e.value > 0 : e.value < 0);
    return e;
  }
};

std::vector<PlantRuns> ByPlant(const std::vector<RunRecord>& runs) {
  std::vector<PlantRuns> out;
  for (const auto& r : runs) {
    auto it = std::find_if(out.begin(), out.end(),
                           [&](const PlantRuns& p) { return p.plant == r.scenario.plant.name; });
    if (it == out.end()) {
      out.push_back({r.scenario.plant.name, false, {}});
      it = out.end() - 1;
    }
    it->runs.push_back(&r);
    it->bullet = it->bullet || r.scenario.plant.type == "bullet";
  }
  return out;
}

// The obstacle figures' claims (see paper.h), per plant.
void ObstacleClaims(const std::string& figure, const std::vector<RunRecord>& runs,
                    const ClaimOptions& o, std::vector<ClaimCheck>* out) {
  for (const PlantRuns& on : ByPlant(runs)) {
    const std::string& plant = on.plant;
    for (const auto& c : o.obstacle_aware) {
      if (!on.Present(c)) continue;
      out->push_back(on.KeepsOut(figure, c, "every sphere"));
      out->push_back(AtMost(figure, plant,
                            fmt::format("{} path_ratio <= {}", c, o.obstacle_path_ratio),
                            MeanOf(runs, c, plant, &RunMetrics::path_ratio), o.obstacle_path_ratio));
    }
    if (on.Present(o.obstacle_free))
      out->push_back(on.Enters(figure, o.obstacle_free, "a sphere"));
    if (o.obstacle_aware.size() >= 2 && on.Present(o.obstacle_aware[0]) &&
        on.Present(o.obstacle_aware[1])) {
      const std::string& penalised = o.obstacle_aware[0];
      const std::string& soft = o.obstacle_aware[1];
      ClaimCheck conservative{figure, plant,
                              fmt::format("{} RMSE away from the obstacles >= {}'s", soft,
                                          penalised)};
      const double s = MeanOf(runs, soft, plant, &RunMetrics::rmse_away_m);
      const double p = MeanOf(runs, penalised, plant, &RunMetrics::rmse_away_m);
      conservative.applicable = std::isfinite(s) && std::isfinite(p) && p > 0;
      conservative.value = conservative.applicable ? s / p : NAN;
      conservative.limit = 1;
      conservative.pass = conservative.applicable && conservative.value >= 1;
      out->push_back(conservative);
    }
  }
}

// The narrow hole's claims (see paper.h), per plant: soft_mpc keeps the arm in the hole and
// still tracks the circle; the MPC without obstacle terms hits the plate.
void NarrowHoleClaims(const std::vector<RunRecord>& runs, const ClaimOptions& o,
                      std::vector<ClaimCheck>* out) {
  const std::string figure = "narrow_hole";
  for (const PlantRuns& on : ByPlant(runs)) {
    const std::string& soft = o.obstacle_aware.size() >= 2 ? o.obstacle_aware[1] : "soft_mpc";
    if (on.Present(soft)) {
      out->push_back(on.KeepsOut(figure, soft, "the plate"));
      out->push_back(AtMost(figure, on.plant,
                            fmt::format("{} RMSE <= {} m through the hole", soft,
                                        o.narrow_hole_rmse_m),
                            MeanOf(runs, soft, on.plant, &RunMetrics::rmse_m),
                            o.narrow_hole_rmse_m));
    }
    if (on.Present(o.obstacle_free))
      out->push_back(on.Enters(figure, o.obstacle_free, "the plate"));
  }
}

}  // namespace

// sim_to_real: per replayed log, the twin's median RMS and the median fast part of its error
// within ±tolerance of the real run's, and the real error inside its seeds' spread most of the
// time; every other plant (the twin without its parts) fails the first two, or they are too loose
// to mean anything.
void SimToRealClaims(const std::vector<RunRecord>& runs, const ClaimOptions& o,
                     std::vector<ClaimCheck>* out) {
  for (const SimToRealRow& r :
       SimToRealRows(runs, o.sim_to_real_band_lo_hz, o.sim_to_real_band_hi_hz)) {
    const std::string log = std::filesystem::path(r.real.file).filename().string();
    const double off = std::abs(r.median_rmse_m / r.real.rmse_m - 1);
    const double off_fast = std::abs(r.median_fast_m / r.real_fast_m - 1);
    const std::string band =
        fmt::format("{:g}-{:g} Hz", o.sim_to_real_band_lo_hz, o.sim_to_real_band_hi_hz);
    const bool twin = r.plant == o.sim_to_real_plant;
    if (!twin) {
      ClaimCheck c{"sim_to_real", r.plant,
                   fmt::format("{}: median RMS {:.1f} mm against the real run's {:.1f} mm, fast "
                               "part ({}) {:.1f} mm against {:.1f} mm; the larger |ratio - 1| > "
                               "{:g} (a twin without its parts must fail the ±{:g} claims)",
                               log, 1e3 * r.median_rmse_m, 1e3 * r.real.rmse_m, band,
                               1e3 * r.median_fast_m, 1e3 * r.real_fast_m,
                               o.sim_to_real_tolerance, o.sim_to_real_tolerance)};
      c.value = std::max(off, off_fast);
      c.limit = o.sim_to_real_tolerance;
      c.applicable = std::isfinite(off) && std::isfinite(off_fast);
      c.pass = c.applicable && c.value > c.limit;
      out->push_back(c);
      continue;
    }
    ClaimCheck c{"sim_to_real", r.plant,
                 fmt::format("{}: median RMS over {} seeds {:.1f} mm against the real run's "
                             "{:.1f} mm; |ratio - 1| <= {:g}",
                             log, r.rmse_m.size(), 1e3 * r.median_rmse_m, 1e3 * r.real.rmse_m,
                             o.sim_to_real_tolerance)};
    c.value = off;
    c.limit = o.sim_to_real_tolerance;
    c.applicable = std::isfinite(off);
    c.pass = c.applicable && off <= c.limit;
    out->push_back(c);
    ClaimCheck fast{"sim_to_real", r.plant,
                    fmt::format("{}: median fast part of the error ({}) over {} seeds {:.1f} mm "
                                "against the real run's {:.1f} mm; |ratio - 1| <= {:g}",
                                log, band, r.fast_m.size(), 1e3 * r.median_fast_m,
                                1e3 * r.real_fast_m, o.sim_to_real_tolerance)};
    fast.value = off_fast;
    fast.limit = o.sim_to_real_tolerance;
    fast.applicable = std::isfinite(off_fast);
    fast.pass = fast.applicable && off_fast <= fast.limit;
    out->push_back(fast);
    ClaimCheck in{"sim_to_real", r.plant,
                  fmt::format("{}: the real error inside the {} seeds' spread at least {:g} of "
                              "the time ({} samples)",
                              log, r.rmse_m.size(), o.sim_to_real_inside, r.samples)};
    in.value = r.inside_fraction;
    in.limit = o.sim_to_real_inside;
    in.applicable = std::isfinite(r.inside_fraction);
    in.pass = in.applicable && in.value >= in.limit;
    out->push_back(in);
  }
}

// twin_damping: the shipped twin's fast-part ratios over the fit logs, their geometric mean, is
// the closest to 1 of the damping grid's plants.
void TwinDampingClaims(const std::vector<RunRecord>& runs, const ClaimOptions& o,
                       std::vector<ClaimCheck>* out) {
  const auto means = FastRatioGeometricMeans(
      SimToRealRows(runs, o.sim_to_real_band_lo_hz, o.sim_to_real_band_hi_hz));
  double shipped = NAN, best_other = INFINITY;
  std::string best;
  for (const auto& [plant, gm] : means) {
    const double off = std::abs(std::log(gm));
    if (plant == o.sim_to_real_plant) {
      shipped = off;
    } else if (!(off >= best_other)) {
      best_other = off;
      best = plant;
    }
  }
  ClaimCheck c{"twin_damping", o.sim_to_real_plant,
               fmt::format("the fast part of the error over the fit logs' replays, replay / "
                           "real as a geometric mean over the logs: |log| of the shipped "
                           "twin's <= every other damping's (best other: {})",
                           best.empty() ? "none" : best)};
  c.value = shipped;
  c.limit = best_other;
  c.applicable = std::isfinite(shipped) && !best.empty();
  c.pass = c.applicable && shipped <= best_other;
  out->push_back(c);
}

// twin: our controllers on the twin, per scenario and plant (the controllers' model): the paper's
// circle claim (each MPC's RMSE ≤ ½ quasi-static's, means over seeds) and no command outside its
// limits.
void TwinClaims(const std::vector<RunRecord>& runs, const ClaimOptions& o,
                std::vector<ClaimCheck>* out) {
  std::vector<std::pair<std::string, std::string>> cases;
  std::vector<std::string> mpcs;
  for (const auto& r : runs) {
    const std::pair<std::string, std::string> c{r.scenario.name, r.scenario.plant.name};
    if (std::find(cases.begin(), cases.end(), c) == cases.end()) cases.push_back(c);
    const std::string& name = r.scenario.controller.name;
    if (name != o.baseline && name.find(o.mpc_marker) != std::string::npos &&
        std::find(mpcs.begin(), mpcs.end(), name) == mpcs.end())
      mpcs.push_back(name);
  }
  for (const auto& [scenario, plant] : cases) {
    const double base = MeanIn(runs, scenario, o.baseline, plant, &RunMetrics::rmse_m);
    for (const auto& mpc : mpcs) {
      out->push_back(RatioAtMost(
          "twin", plant,
          fmt::format("{}: {} RMSE <= {} x {} RMSE", scenario, mpc, o.rmse_ratio, o.baseline),
          MeanIn(runs, scenario, mpc, plant, &RunMetrics::rmse_m), base, o.rmse_ratio));
    }
    int violations = 0;
    for (const auto& r : runs)
      if (r.scenario.name == scenario && r.scenario.plant.name == plant)
        violations += r.metrics.limit_violations;
    out->push_back(AtMost("twin", plant,
                          fmt::format("{}: commands outside their limits (every controller)", scenario),
                          violations, 0));
  }
}

namespace {

// circle: the paper's "at 50 Hz MPC matches other controllers", per plant: the best MPC at
// 50 Hz against each lab controller at 50 Hz and at its own rate.
void LabRateClaims(const std::string& figure, const std::vector<RunRecord>& runs,
                   const ClaimOptions& o, std::vector<ClaimCheck>* out) {
  std::vector<std::string> plants, fast_mpcs, labs;
  auto add = [](std::vector<std::string>& v, const std::string& x) {
    if (std::find(v.begin(), v.end(), x) == v.end()) v.push_back(x);
  };
  for (const auto& r : runs) {
    const std::string& c = r.scenario.controller.name;
    add(plants, r.scenario.plant.name);
    if (IsMpc(c, o) && EndsWith(c, o.fast_suffix)) add(fast_mpcs, c);
    for (const auto& lab : o.lab_controllers)
      if (c.rfind(lab, 0) == 0 && !EndsWith(c, o.slow_suffix)) add(labs, c);
  }
  if (fast_mpcs.empty() || labs.empty()) return;
  for (const auto& plant : plants) {
    std::string best;
    double best_rmse = INFINITY;
    for (const auto& m : fast_mpcs) {
      const double v = MeanOf(runs, m, plant, &RunMetrics::rmse_m);
      if (v < best_rmse) best_rmse = v, best = m;
    }
    for (const auto& lab : labs) {
      out->push_back(RatioAtMost(
          figure, plant, fmt::format("best MPC at 50 Hz ({}) RMSE <= {} RMSE", best, lab),
          best_rmse, MeanOf(runs, lab, plant, &RunMetrics::rmse_m), 1.0));
    }
  }
}

// learned: per scenario, the residual MPC against the physics MPC (never worse on a matched
// plant, better under mismatch); the learned models' fit data disjoint from the evaluation.
void LearnedClaims(const std::vector<RunRecord>& runs, const ClaimOptions& o,
                   std::vector<ClaimCheck>* out) {
  std::vector<std::string> scenarios, plants;
  auto add = [](std::vector<std::string>& v, const std::string& x) {
    if (std::find(v.begin(), v.end(), x) == v.end()) v.push_back(x);
  };
  for (const auto& r : runs) {
    add(scenarios, r.scenario.name);
    add(plants, r.scenario.plant.name);
  }
  const std::vector<LearnedFit> fits = LearnedFits(runs);
  for (const auto& plant : plants) {
    const bool matched = std::find(o.learned_matched_plants.begin(), o.learned_matched_plants.end(),
                                   plant) != o.learned_matched_plants.end();
    for (const auto& sc : scenarios) {
      const double phys = MeanIn(runs, sc, o.learned_physics, plant, &RunMetrics::rmse_m);
      const double res = MeanIn(runs, sc, o.learned_residual, plant, &RunMetrics::rmse_m);
      if (!std::isfinite(phys) && !std::isfinite(res)) continue;
      out->push_back(RatioAtMost(
          "learned", plant,
          matched ? fmt::format("{}: {} RMSE <= {} x {} RMSE (matched plant: never worse)", sc,
                                o.learned_residual, o.learned_matched_tolerance, o.learned_physics)
                  : fmt::format("{}: {} RMSE <= {} RMSE (mismatch: better)", sc,
                                o.learned_residual, o.learned_physics),
          res, phys, matched ? o.learned_matched_tolerance : 1.0));
    }
    ClaimCheck d{"learned", plant,
                 "learned models fitted on excitation runs of this plant disjoint from the "
                 "evaluation (problems)"};
    int models = 0, problems = 0;
    for (const auto& f : fits) {
      if (f.plant != plant) continue;
      ++models;
      problems += static_cast<int>(f.problems.size());
    }
    d.applicable = models > 0;
    d.value = problems;
    d.limit = 0;
    d.pass = d.applicable && problems == 0;
    out->push_back(d);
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
  if (figure == "twin_damping") {
    TwinDampingClaims(runs, o, &out);
    return out;
  }
  if (figure == "sim_to_real") {
    SimToRealClaims(runs, o, &out);
    return out;
  }
  if (figure == "twin") {
    TwinClaims(runs, o, &out);
    return out;
  }
  if (figure == "lap_time" || figure == "rate" || figure == "horizon")
    SweepClaims(figure, runs, o, &out);
  if (figure == "underactuated") UnderactuatedClaims(runs, o, &out);
  if (figure == "learned") LearnedClaims(runs, o, &out);
  if (figure == "obstacle" || figure == "two_obstacles") ObstacleClaims(figure, runs, o, &out);
  if (figure == "narrow_hole") NarrowHoleClaims(runs, o, &out);
  if (figure == "circle" || figure == "baselines_twin") LabRateClaims(figure, runs, o, &out);
  for (const auto& plant : plants) {
    for (const auto& mpc : mpcs) {
      if (figure == "circle") {
        out.push_back(RatioAtMost(
            figure, plant, fmt::format("{} RMSE <= {} x {} RMSE", mpc, o.rmse_ratio, o.baseline),
            MeanOf(runs, mpc, plant, &RunMetrics::rmse_m),
            MeanOf(runs, o.baseline, plant, &RunMetrics::rmse_m), o.rmse_ratio));
      } else if (figure == "square") {
        double worst = -INFINITY;  // every seed must pass: the worst one counts
        for (const auto& r : runs) {
          if (r.scenario.controller.name == mpc && r.scenario.plant.name == plant) {
            worst = std::max(worst, r.metrics.corner_overshoot_m);
          }
        }
        out.push_back(AtMost(figure, plant,
                             fmt::format("{} corner overshoot <= {} m", mpc, o.corner_overshoot_m),
                             worst, o.corner_overshoot_m));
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

std::string DegradationTable(const std::vector<RunRecord>& runs) {
  // Per controller and plant family (the plant name's prefix before '_'): the RMSE of every
  // mismatch case over the same scenario's on "<family>_nominal".
  struct Cell {
    std::vector<double> ratios, nominal, mismatched;  // mismatched: RMSE (m) of each case
  };
  std::vector<std::string> controllers, families;
  std::map<std::pair<std::string, std::string>, Cell> cells;
  std::set<std::tuple<std::string, std::string, std::string>> seen;  // scenario, controller, plant
  for (const auto& r : runs) {
    const std::string& plant = r.scenario.plant.name;
    const std::string& c = r.scenario.controller.name;
    const std::string family = plant.substr(0, plant.find('_'));
    const std::string nominal = family + "_nominal";
    if (!seen.insert({r.scenario.name, c, plant}).second) continue;
    const double base = MeanIn(runs, r.scenario.name, c, nominal, &RunMetrics::rmse_m);
    const double v = MeanIn(runs, r.scenario.name, c, plant, &RunMetrics::rmse_m);
    if (!(base > 0) || !std::isfinite(v)) continue;
    if (std::find(controllers.begin(), controllers.end(), c) == controllers.end())
      controllers.push_back(c);
    if (std::find(families.begin(), families.end(), family) == families.end())
      families.push_back(family);
    Cell& cell = cells[{c, family}];
    if (plant == nominal) {
      cell.nominal.push_back(v);
    } else {
      cell.ratios.push_back(v / base);
      cell.mismatched.push_back(v);
    }
  }
  if (cells.empty()) return "";
  auto median = [](std::vector<double> v) -> double {
    if (v.empty()) return NAN;
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  };
  std::string md =
      "\nWhich controller degrades least: per controller, the median nominal RMSE over the "
      "scenarios and, over every mismatch case and scenario, the median and the largest RMSE "
      "and the median and the largest ratio of its RMSE to its own nominal RMSE (same "
      "scenario, same plant family)\n\n| controller |";
  for (const auto& f : families)
    md += fmt::format(" {0} nominal (mm) | {0} median (mm) | {0} max (mm) | {0} median ratio | "
                      "{0} max ratio |",
                      f);
  md += "\n|---|";
  for (std::size_t i = 0; i < families.size(); ++i) md += "---:|---:|---:|---:|---:|";
  md += "\n";
  for (const auto& c : controllers) {
    md += "| " + c + " |";
    for (const auto& f : families) {
      const auto it = cells.find({c, f});
      if (it == cells.end() || it->second.ratios.empty()) {
        md += " — | — | — | — | — |";
        continue;
      }
      const auto& r = it->second.ratios;
      const auto& m = it->second.mismatched;
      md += fmt::format(" {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} |",
                        1e3 * median(it->second.nominal), 1e3 * median(m),
                        1e3 * *std::max_element(m.begin(), m.end()), median(r),
                        *std::max_element(r.begin(), r.end()));
    }
    md += "\n";
  }
  return md;
}

// learned: per scenario and plant, each controller's RMSE / path ratio / p99 solve (means over
// seeds), the Koopman MPC against the physics MPC, and the files and seeds of every fit.
static std::string LearnedTable(const std::vector<RunRecord>& runs, const ClaimOptions& o) {
  std::vector<std::string> scenarios, plants, controllers;
  auto add = [](std::vector<std::string>& v, const std::string& x) {
    if (std::find(v.begin(), v.end(), x) == v.end()) v.push_back(x);
  };
  for (const auto& r : runs) {
    add(scenarios, r.scenario.name);
    add(plants, r.scenario.plant.name);
    add(controllers, r.scenario.controller.name);
  }
  if (runs.empty()) return "";
  std::string md =
      "\nlearned: RMSE (mm) / path ratio / p99 solve (ms), means over seeds\n\n| scenario | plant |";
  for (const auto& c : controllers) md += " " + c + " |";
  md += "\n|---|---|";
  for (std::size_t i = 0; i < controllers.size(); ++i) md += "---:|";
  md += "\n";
  std::string wins, losses;
  for (const auto& sc : scenarios) {
    for (const auto& plant : plants) {
      md += "| " + sc + " | " + plant + " |";
      for (const auto& c : controllers) {
        const double rmse = MeanIn(runs, sc, c, plant, &RunMetrics::rmse_m);
        if (!std::isfinite(rmse)) {
          md += " — |";
          continue;
        }
        md += fmt::format(" {:.2f} / {:.2f} / {:.2f} |", 1e3 * rmse,
                          MeanIn(runs, sc, c, plant, &RunMetrics::path_ratio),
                          MeanIn(runs, sc, c, plant, &RunMetrics::solve_ms_p99));
      }
      md += "\n";
      const double k = MeanIn(runs, sc, o.learned_koopman, plant, &RunMetrics::rmse_m);
      const double p = MeanIn(runs, sc, o.learned_physics, plant, &RunMetrics::rmse_m);
      const double q = MeanIn(runs, sc, o.baseline, plant, &RunMetrics::rmse_m);
      if (std::isfinite(k) && std::isfinite(p)) {
        std::string& to = k < p ? wins : losses;
        to += fmt::format("- {} on {}: {} {:.2f} mm, {} {:.2f} mm (ratio {:.2f}){}\n", sc, plant,
                          o.learned_koopman, 1e3 * k, o.learned_physics, 1e3 * p, k / p,
                          std::isfinite(q) ? fmt::format(", {} {:.2f} mm", o.baseline, 1e3 * q)
                                           : std::string());
      }
    }
  }
  if (!wins.empty() || !losses.empty()) {
    md += fmt::format("\nWhere {} tracks better than {} (RMSE):\n\n{}", o.learned_koopman,
                      o.learned_physics, wins.empty() ? "- nowhere\n" : wins);
    md += fmt::format("\nWhere it tracks worse:\n\n{}", losses.empty() ? "- nowhere\n" : losses);
  }
  const std::vector<LearnedFit> fits = LearnedFits(runs);
  if (!fits.empty()) {
    md += "\nWhat each learned model was fitted on (learned_fits.csv):\n\n";
    for (const auto& f : fits) {
      std::string logs;
      for (std::size_t i = 0; i < f.logs.size(); ++i) {
        const ExcitationRecord& x = f.records[i];
        logs += fmt::format("{}{} ({} on {}, seed {}, {:g} s)", logs.empty() ? "" : ", ",
                            f.logs[i], x.kind, x.plant_name, x.seed, x.duration_s);
      }
      md += fmt::format("- {} on {}: {} {}: {}{}\n", f.controller, f.plant, f.kind, f.model_file,
                        logs.empty() ? "no fit logs" : logs,
                        f.problems.empty() ? "" : fmt::format(" — {} problem(s)", f.problems.size()));
      for (const auto& pr : f.problems) md += "  - " + pr + "\n";
    }
  }
  return md;
}

std::string FigureNumbers(const std::string& figure, const std::vector<RunRecord>& runs,
                          const ClaimOptions& o) {
  std::string md;
  if (figure == "sim_to_real" || figure == "twin_damping") {
    const auto rows = SimToRealRows(runs, o.sim_to_real_band_lo_hz, o.sim_to_real_band_hi_hz);
    md = FormatSimToReal(rows);
    if (figure == "sim_to_real") return md;
    md += "\nThe fast part's ratio replay / real, geometric mean over the logs (1: the real "
          "runs' swing)\n\n| plant | geometric mean |\n|---|---:|\n";
    for (const auto& [plant, gm] : FastRatioGeometricMeans(rows))
      md += fmt::format("| {} | {:.2f} |\n", plant, gm);
    return md;
  }
  const std::vector<Curve> curves = CurvesOf(runs);
  if (!curves.empty()) {
    // One table per plant: the swept value down, per controller RMSE / p99 solve / misses.
    std::vector<std::string> plants;
    for (const auto& c : curves)
      if (std::find(plants.begin(), plants.end(), c.plant) == plants.end())
        plants.push_back(c.plant);
    const std::string sweep = curves.front().points.front().sweep;
    for (const auto& plant : plants) {
      std::vector<const Curve*> row_curves;
      std::vector<double> values;
      for (const auto& c : curves) {
        if (c.plant != plant) continue;
        row_curves.push_back(&c);
        for (const auto& p : c.points)
          if (std::find(values.begin(), values.end(), p.value) == values.end())
            values.push_back(p.value);
      }
      std::sort(values.begin(), values.end());
      md += fmt::format("\n{} on {}: RMSE (mm) / p99 solve (ms) / deadline misses\n\n| {} |",
                        figure, plant, sweep);
      for (const auto* c : row_curves) md += " " + c->controller + " |";
      md += "\n|---:|";
      for (std::size_t i = 0; i < row_curves.size(); ++i) md += "---:|";
      md += "\n";
      for (double v : values) {
        md += fmt::format("| {:g} |", v);
        for (const auto* c : row_curves) {
          const SweepPoint* p = PointAt(c, v);
          md += p ? fmt::format(" {:.2f} / {:.2f} / {} |", 1e3 * p->rmse_m, p->solve_ms_p99,
                                p->deadline_misses)
                  : " — |";
        }
        md += "\n";
      }
    }
    if (figure == "lap_time") {
      md += fmt::format("\nShortest lap period from which the RMSE stays within {:g} mm "
                        "(interpolated):\n\n",
                        1e3 * o.lap_rmse_m);
      for (const auto& c : curves) {
        const auto& p = c.points;
        int last_over = -1;
        for (int i = 0; i < static_cast<int>(p.size()); ++i)
          if (!(p[i].rmse_m <= o.lap_rmse_m)) last_over = i;
        std::string at;
        if (last_over < 0) {
          at = fmt::format("<= {:g} s (every period)", p.front().value);
        } else if (last_over + 1 == static_cast<int>(p.size())) {
          at = fmt::format("> {:g} s (none swept)", p.back().value);
        } else {
          const SweepPoint &a = p[last_over], &b = p[last_over + 1];
          const double v =
              a.value + (o.lap_rmse_m - a.rmse_m) * (b.value - a.value) / (b.rmse_m - a.rmse_m);
          at = fmt::format("{:.1f} s", v);
        }
        md += fmt::format("- {} on {}: {}\n", c.controller, c.plant, at);
      }
    }
  }
  if (figure == "underactuated") {
    md += fmt::format("\nRMSE with the underactuated model ({}) against the one-section model "
                      "({}) on the same plant:\n\n",
                      o.underactuated_scenario, o.one_section_scenario);
    std::vector<std::pair<std::string, std::string>> seen;
    for (const auto& r : runs) {
      const auto key = std::make_pair(r.scenario.plant.name, r.scenario.controller.name);
      if (r.scenario.name != o.underactuated_scenario ||
          std::find(seen.begin(), seen.end(), key) != seen.end())
        continue;
      seen.push_back(key);
      const double a =
          MeanIn(runs, o.underactuated_scenario, key.second, key.first, &RunMetrics::rmse_m);
      const double b =
          MeanIn(runs, o.one_section_scenario, key.second, key.first, &RunMetrics::rmse_m);
      md += fmt::format("- {} on {}: {:.2f} mm against {:.2f} mm (ratio {:.2f})\n", key.second,
                        key.first, 1e3 * a, 1e3 * b, a / b);
    }
  }
  if (figure == "robustness") md += DegradationTable(runs);
  if (figure == "learned") md += LearnedTable(runs, o);
  return md;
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

namespace softmpc {

const PaperFigure* PaperFigureOfSuite(const std::string& suite_name) {
  for (const PaperFigure& f : PaperFigures())
    if (std::filesystem::path(f.suite).stem().string() == suite_name) return &f;
  return nullptr;
}

std::vector<ClaimCheck> WriteFigurePage(const PaperFigure& figure, const std::filesystem::path& dir,
                                        const std::vector<RunRecord>& runs,
                                        const std::vector<std::string>& notes,
                                        const ReportOptions& options, std::string* plot_problem) {
  const std::vector<ClaimCheck> claims = CheckClaims(figure.name, runs);
  WriteSummaryHtml(dir, runs, FormatClaims(claims), notes);
  plot_problem->clear();
  if (figure.name == "learned")
    WriteFileAtomic(dir / "learned_fits.csv", FormatLearnedFitsCsv(LearnedFits(runs)));
  if ((figure.name == "sim_to_real" || figure.name == "twin_damping") && options.plots)
    WriteSimToRealPlots(dir, runs, options.plot.gnuplot, plot_problem);
  return claims;
}

}  // namespace softmpc
