#include "experiments/metrics.h"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <utility>
#include <limits>
#include <optional>
#include <stdexcept>

#include "model/arm_data.h"
#include "model/kinematics.h"

namespace softmpc {

MetricsOptions MetricsOptionsFor(const Scenario& s, double p_max_pa) {
  MetricsOptions o;
  o.skip_s = s.metrics_skip_s;
  o.max_lag_s = s.metrics_max_lag_s;
  o.p_max_pa = p_max_pa;
  o.control_period_s = s.control_period_s();
  const Reference ref(s.reference);
  o.plane_normal = ref.PlaneNormal();
  o.obstacles = s.obstacles;
  o.corners = ref.Corners();
  if (!s.obstacles.empty()) {
    try {
      o.arm = std::make_shared<const ArmModel>(ArmModel::FromYaml(s.arm_file));
    } catch (const std::exception&) {
      // No readable arm file (a moved run directory): no whole-arm clearance.
    }
  }
  return o;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double h = (static_cast<double>(v.size()) - 1) * std::clamp(p, 0.0, 1.0);
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (h - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

namespace {

// RMS of tip[k] − ref[k − shift] over the counted rows k (with k − shift ≥ 0).
double ShiftedRms(const RunLog& log, const std::vector<std::size_t>& rows, std::size_t shift) {
  double sum = 0;
  int n = 0;
  for (std::size_t k : rows) {
    if (k < shift) continue;
    sum += (log.rows[k].tip - log.rows[k - shift].ref).squaredNorm();
    ++n;
  }
  return n ? std::sqrt(sum / n) : NAN;
}

}  // namespace

RunMetrics ComputeMetrics(const RunLog& log, const MetricsOptions& o) {
  RunMetrics m;
  const Eigen::Vector3d n = o.plane_normal.normalized();
  std::vector<std::size_t> counted;
  std::vector<double> solve;
  double sum2 = 0, sum2_plane = 0;
  double max_err = 0, max_plane = 0;
  double clearance = std::numeric_limits<double>::infinity();
  double arm_clearance = std::numeric_limits<double>::infinity();
  double sum2_away = 0;
  int away = 0;
  const bool arm = o.arm && !o.obstacles.empty() && o.arm->nq() == log.nq;
  std::optional<ArmData> arm_data;
  if (arm) arm_data.emplace(o.arm->MakeData());
  std::vector<ArmPoint> points;
  const int per_section = ArmSamplesPerSection(o.obstacles);
  for (std::size_t k = 0; k < log.rows.size(); ++k) {
    const LogRow& r = log.rows[k];
    solve.push_back(r.solve_ms);
    if (r.deadline_miss) ++m.deadline_misses;
    if (r.fallback) ++m.fallbacks;
    if (r.status == "iteration_limit" || r.status == "time_limit") ++m.capped_solves;
    if (o.control_period_s > 0 && r.solve_ms > o.control_period_s * 1e3) ++m.overruns;
    bool bad = r.p_cmd.size() != log.num_chambers || !r.p_cmd.allFinite();
    if (!bad)
      bad = (r.p_cmd.array() < -o.limit_tolerance_pa).any() ||
            (r.p_cmd.array() > o.p_max_pa + o.limit_tolerance_pa).any();
    if (bad) ++m.limit_violations;
    if (r.time_s < o.skip_s - 1e-12) continue;
    counted.push_back(k);
    if (r.contacts > 0) ++m.contacts;
    const Eigen::Vector3d e = r.tip - r.ref;
    const Eigen::Vector3d ep = e - e.dot(n) * n;
    sum2 += e.squaredNorm();
    sum2_plane += ep.squaredNorm();
    max_err = std::max(max_err, e.norm());
    max_plane = std::max(max_plane, ep.norm());
    if (!o.obstacles.empty()) {
      const double c = SignedDistance(o.obstacles, r.tip);
      clearance = std::min(clearance, c);
      if (c < 0) ++m.obstacle_hits;
      if (SignedDistance(o.obstacles, r.ref) > o.away_margin_m) sum2_away += e.squaredNorm(), ++away;
    }
    if (arm && r.q.size() == log.nq && r.q.allFinite()) {
      ArmSamplePoints(*o.arm, *arm_data, r.q, &points, per_section);
      bool arm_hit = false;
      for (const ArmPoint& x : points) {
        const double c = SignedDistance(o.obstacles, x.position) - x.radius_m;
        arm_clearance = std::min(arm_clearance, c);
        arm_hit = arm_hit || c < 0;
      }
      if (arm_hit) ++m.arm_obstacle_hits;
    }
  }
  m.samples = static_cast<int>(counted.size());
  {
    double tip_path = 0, ref_path = 0;
    for (std::size_t i = 1; i < counted.size(); ++i) {
      const LogRow& a = log.rows[counted[i - 1]];
      const LogRow& b = log.rows[counted[i]];
      tip_path += (b.tip - a.tip).norm();
      ref_path += (b.ref - a.ref).norm();
    }
    if (ref_path > 1e-6 && std::isfinite(tip_path)) m.path_ratio = tip_path / ref_path;
  }
  if (m.samples > 0) {
    m.rmse_m = std::sqrt(sum2 / m.samples);
    m.rmse_plane_m = std::sqrt(sum2_plane / m.samples);
    m.max_err_m = max_err;
    m.max_err_plane_m = max_plane;
    if (!o.obstacles.empty()) m.min_clearance_m = clearance;
    if (arm) m.min_arm_clearance_m = arm_clearance;
    if (away > 0) m.rmse_away_m = std::sqrt(sum2_away / away);
  }
  if (!solve.empty()) {
    m.solve_ms_p50 = Percentile(solve, 0.5);
    m.solve_ms_p99 = Percentile(solve, 0.99);
    m.solve_ms_max = *std::max_element(solve.begin(), solve.end());
  }
  // Lag: best integer shift in rows, then a parabola through its neighbours.
  if (m.samples > 1 && log.rows.size() > 1) {
    const double dt = log.rows[1].time_s - log.rows[0].time_s;
    const auto max_shift =
        dt > 0 ? static_cast<std::size_t>(std::floor(o.max_lag_s / dt + 1e-9)) : 0;
    std::vector<double> rms;
    for (std::size_t s = 0; s <= max_shift; ++s) {
      const double v = ShiftedRms(log, counted, s);
      if (std::isnan(v)) break;
      rms.push_back(v);
    }
    if (!rms.empty()) {
      const auto best =
          static_cast<std::size_t>(std::min_element(rms.begin(), rms.end()) - rms.begin());
      double shift = static_cast<double>(best);
      if (best > 0 && best + 1 < rms.size()) {
        const double a = rms[best - 1], b = rms[best], c = rms[best + 1];
        const double den = a - 2 * b + c;
        if (den > 0) shift += 0.5 * (a - c) / den;
      }
      m.mean_lag_s = shift * dt;
    }
  }
  if (!o.corners.empty()) {
    double worst = -std::numeric_limits<double>::infinity();
    for (const auto& c : o.corners) {
      for (const LogRow& r : log.rows) {
        if (r.time_s < o.skip_s - 1e-12) continue;
        if (r.time_s < c.time_s - c.edge_time_s / 2 || r.time_s > c.time_s + c.edge_time_s / 4)
          continue;
        worst = std::max(worst, (r.tip - c.point).dot(c.incoming));
      }
    }
    if (std::isfinite(worst)) m.corner_overshoot_m = worst;
  }
  return m;
}

namespace {
constexpr double kMaxLogPositionM = 1e3;  // no arm reaches a kilometre
}  // namespace

void CheckLogForMetrics(const RunLog& log, const std::string& source) {
  if (log.rows.empty())
    throw std::runtime_error(source + ": the log has no rows (header only); no metrics");
  auto fail = [&](std::size_t k, const std::string& column, const std::string& why) {
    // Line 1 is the header; empty lines are not rows (so this is the row's line when there are
    // none, as softmpc writes them).
    throw std::runtime_error(
        fmt::format("{}:{}: column {}: {}; no metrics", source, k + 2, column, why));
  };
  static const char* kXyz[] = {"x", "y", "z"};
  for (std::size_t k = 0; k < log.rows.size(); ++k) {
    const LogRow& r = log.rows[k];
    if (!std::isfinite(r.time_s)) fail(k, "time_s", "time is not finite");
    if (k > 0 && !(r.time_s > log.rows[k - 1].time_s))
      fail(k, "time_s",
           fmt::format("time {} does not increase (previous row {})", r.time_s,
                       log.rows[k - 1].time_s));
    for (int i = 0; i < 3; ++i) {
      if (!std::isfinite(r.ref[i]))
        fail(k, fmt::format("ref_{}_m", kXyz[i]), "reference is not finite");
      if (!std::isfinite(r.tip[i])) fail(k, fmt::format("tip_{}_m", kXyz[i]), "tip is not finite");
      // Finite but absurd (1e308 m): its square overflows and every metric would be NaN.
      for (const auto& [v, what] : {std::pair{r.ref[i], "ref"}, std::pair{r.tip[i], "tip"}})
        if (std::abs(v) > kMaxLogPositionM)
          fail(k, fmt::format("{}_{}_m", what, kXyz[i]),
               fmt::format("{} {:g} m is not a position (|x| <= {:g} m)", what, v,
                           kMaxLogPositionM));
    }
    if (!std::isfinite(r.solve_ms) || r.solve_ms < 0)
      fail(k, "solve_ms", fmt::format("solve time {} is not a finite duration", r.solve_ms));
  }
}

}  // namespace softmpc
