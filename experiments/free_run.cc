#include "experiments/free_run.h"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>
#include <stdexcept>

#include "identification/simulation.h"
#include "plants/plant_core.h"
#include "plants/twin_plant.h"

namespace softmpc {
namespace {

// Time slack when comparing sample times.
constexpr double kSlack = 1e-12;

// The q a plant's measurement gives: a twin's measured q (its latency, noise and dropouts),
// otherwise the truth.
Eigen::VectorXd ObservedQ(Plant& plant) {
  const Measurement& m = plant.Measure();
  if (const auto* twin = dynamic_cast<const TwinPlant*>(&plant)) return twin->measured_q();
  return m.q_true;
}

struct Window {
  int begin = 0, end = 0;  // log samples [begin, end): begin is the start state, the rest scored
};

std::vector<Window> Windows(const TimeSeriesLog& log, double horizon, double stride, double max_gap,
                            int min_piece) {
  std::vector<Window> out;
  for (auto [b, e] : log.ContiguousPieces(max_gap)) {
    if (e - b < min_piece) continue;
    double next_start = log.time[b];
    for (int k0 = b; k0 < e; ++k0) {
      if (log.time[k0] + kSlack < next_start) continue;
      next_start = log.time[k0] + stride;
      int k1 = k0 + 1;
      while (k1 < e && log.time[k1] - log.time[k0] <= horizon + kSlack) ++k1;
      if (k1 - k0 >= 2) out.push_back({k0, k1});
    }
  }
  return out;
}

// Simulated q (rows: samples begin..end-1) of one window; false if the plant failed.
bool ReplayWindow(Plant& plant, const TimeSeriesLog& log, const Eigen::MatrixXd& pressures,
                  const SmoothedSignal& smooth, int piece_begin, const Window& w, double max_step,
                  Eigen::MatrixXd* q) {
  const int k0 = w.begin;
  const Eigen::VectorXd q0 = smooth.value.row(k0 - piece_begin).transpose();
  const Eigen::VectorXd dq0 = smooth.d1.row(k0 - piece_begin).transpose();
  const Eigen::VectorXd p0 = pressures.row(k0).transpose();
  const Eigen::VectorXd held = log.p_cmd.row(k0 > piece_begin ? k0 - 1 : k0).transpose();
  PlantState start = plant.MovingState(q0, dq0, p0, held);
  start.time_s = log.time[k0];  // the log's clock: a twin's disturbance is one path per seed
  plant.Reset(start);
  q->resize(w.end - w.begin, q0.size());
  q->row(0) = ObservedQ(plant).transpose();
  for (int k = k0; k + 1 < w.end; ++k) {
    const double span = log.time[k + 1] - log.time[k];
    const int steps = std::max(1, static_cast<int>(std::ceil(span / max_step - 1e-9)));
    const Eigen::VectorXd c = log.p_cmd.row(k).transpose();
    for (int s = 0; s < steps; ++s) {
      if (plant.Step(span / steps, c) == StepStatus::kIntegratorFailure) return false;
    }
    q->row(k + 1 - k0) = ObservedQ(plant).transpose();
    if (!q->row(k + 1 - k0).allFinite()) return false;
  }
  return true;
}

std::string Pct(double x) { return fmt::format("{:.0f} %", 100 * x); }

}  // namespace

bool FreeRunOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& text) {
    if (why) *why = text;
    return false;
  };
  if (horizons_s.empty()) return fail("horizons_s must not be empty");
  for (double h : horizons_s)
    if (!(h > 0) || h > 1000) return fail("horizons_s must be in (0, 1000] s");
  if (!(min_stride_s > 0) || !(stride_fraction > 0)) return fail("strides must be > 0");
  if (!(max_gap_s > 0)) return fail("max_gap_s must be > 0");
  if (!(max_step_s > 0) || max_step_s > 1) return fail("max_step_s must be in (0, 1] s");
  return smoothing.IsValid(why);
}

FreeRunResult RunFreeRun(const std::vector<TimeSeriesLog>& logs,
                         const std::vector<FreeRunPlant>& plants, int seeds,
                         const FreeRunOptions& options,
                         const std::function<void(const std::string&)>& progress) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("free run: " + why);
  if (seeds < 1) throw std::invalid_argument("free run: seeds must be ≥ 1");
  FreeRunResult result;
  for (const TimeSeriesLog& log : logs) {
    if (!log.has_q() || !log.has_p_cmd())
      throw std::invalid_argument(log.source + ": the free run needs logged q and commands");
    // Smoothed start states per contiguous piece (as MultiStepPredictionError takes them).
    const auto pieces = log.ContiguousPieces(options.max_gap_s);
    std::vector<SmoothedSignal> smooth;
    std::vector<int> piece_of(log.size(), -1);
    for (std::size_t i = 0; i < pieces.size(); ++i) {
      auto [b, e] = pieces[i];
      smooth.push_back(e - b >= options.smoothing.degree + 2
                           ? SmoothDerivatives(log.time.segment(b, e - b),
                                               log.q.middleRows(b, e - b), options.smoothing)
                           : SmoothedSignal{});
      for (int k = b; k < e; ++k) piece_of[k] = static_cast<int>(i);
    }
    // The windows of each horizon, the same for every plant and seed.
    std::map<double, std::vector<Window>> windows_of;
    for (double h : options.horizons_s)
      windows_of[h] = Windows(log, h, std::max(options.min_stride_s, options.stride_fraction * h),
                              options.max_gap_s, options.smoothing.degree + 2);
    for (const FreeRunPlant& fp : plants) {
      const int n_seeds = fp.stochastic ? seeds : 1;
      // Per horizon, per seed: simulated q of every window (for the spread).
      std::map<double, std::vector<std::vector<Eigen::MatrixXd>>> sims;
      Eigen::MatrixXd pressures;  // the plant arm's valves on the commands: the same every seed
      for (int seed = 1; seed <= n_seeds; ++seed) {
        std::unique_ptr<Plant> plant = fp.make(static_cast<std::uint64_t>(seed));
        if (seed == 1) {
          const auto* twin = dynamic_cast<const TwinPlant*>(plant.get());
          const auto* core = dynamic_cast<const PlantCore*>(plant.get());
          if (!twin && !core)
            throw std::invalid_argument(fp.name + ": a plant without an arm model");
          pressures = ActualChamberPressures(log, (twin ? twin->model() : core->model()).params());
        }
        const int nq = static_cast<int>(log.q.cols());
        for (double h : options.horizons_s) {
          FreeRunError err{log.source, fp.name,
                           h,          static_cast<std::uint64_t>(seed),
                           0,          Eigen::VectorXd::Zero(nq),
                           0,          0,
                           0};
          Eigen::VectorXd ss = Eigen::VectorXd::Zero(nq);
          auto& per_seed = sims[h];
          per_seed.emplace_back();
          for (const Window& w : windows_of[h]) {
            Eigen::MatrixXd q;
            ++err.windows;
            const int piece = piece_of[w.begin];
            if (!ReplayWindow(*plant, log, pressures, smooth[piece], pieces[piece].first, w,
                              options.max_step_s, &q)) {
              ++err.diverged;
              per_seed.back().emplace_back();
              continue;
            }
            const Eigen::MatrixXd e = q.bottomRows(w.end - w.begin - 1) -
                                      log.q.middleRows(w.begin + 1, w.end - w.begin - 1);
            ss += e.colwise().squaredNorm().transpose();
            err.samples += static_cast<int>(e.rows());
            per_seed.back().push_back(std::move(q));
          }
          if (err.samples > 0) {
            err.rmse_per_coordinate_rad = (ss / err.samples).cwiseSqrt();
            err.rmse_rad = std::sqrt(ss.sum() / (static_cast<double>(err.samples) * nq));
          }
          err.samples *= nq;
          result.errors.push_back(err);
        }
        if (progress)
          progress(fmt::format("{}: {}{}", log.source, fp.name,
                               fp.stochastic ? fmt::format(" seed {}/{}", seed, n_seeds) : ""));
      }
      if (!fp.stochastic) continue;
      for (auto& [h, per_seed] : sims) {
        FreeRunSpread spread{log.source, fp.name, h, n_seeds, 0, 0};
        long inside = 0;
        const std::vector<Window>& windows = windows_of[h];
        for (std::size_t wi = 0; wi < windows.size(); ++wi) {
          const Window& w = windows[wi];
          for (int k = w.begin + 1; k < w.end; ++k) {
            for (int i = 0; i < log.q.cols(); ++i) {
              double lo = INFINITY, hi = -INFINITY;
              int n = 0;
              for (const auto& seed_sims : per_seed) {
                if (wi >= seed_sims.size() || seed_sims[wi].rows() == 0) continue;
                const double v = seed_sims[wi](k - w.begin, i);
                lo = std::min(lo, v);
                hi = std::max(hi, v);
                ++n;
              }
              if (n < 2) continue;
              ++spread.scored;
              inside += log.q(k, i) >= lo && log.q(k, i) <= hi;
            }
          }
        }
        spread.inside_fraction = spread.scored ? static_cast<double>(inside) / spread.scored : 0;
        result.spreads.push_back(spread);
      }
    }
  }
  return result;
}

std::string FormatFreeRun(const FreeRunResult& result) {
  // Column order: plants as first seen; rows: log × horizon.
  std::vector<std::string> plants, logs;
  std::vector<double> horizons;
  auto add = [](auto* v, const auto& x) {
    if (std::find(v->begin(), v->end(), x) == v->end()) v->push_back(x);
  };
  for (const auto& e : result.errors) {
    add(&plants, e.plant);
    add(&logs, e.log);
    add(&horizons, e.horizon_s);
  }
  std::ostringstream out;
  out << "| log | horizon |";
  for (const auto& p : plants) out << " " << p << " |";
  out << "\n|---|---:|";
  for (std::size_t i = 0; i < plants.size(); ++i) out << "---:|";
  out << "\n";
  for (const auto& log : logs) {
    for (double h : horizons) {
      out << "| " << std::filesystem::path(log).filename().string() << " | " << h << " s |";
      for (const auto& p : plants) {
        std::vector<double> v;
        for (const auto& e : result.errors)
          if (e.log == log && e.plant == p && e.horizon_s == h) v.push_back(e.rmse_rad);
        std::sort(v.begin(), v.end());
        if (v.empty()) {
          out << " |";
        } else if (v.size() == 1) {
          out << fmt::format(" {:.4f} |", v[0]);
        } else {
          std::string in;
          for (const auto& s : result.spreads)
            if (s.log == log && s.plant == p && s.horizon_s == h)
              in = ", inside " + Pct(s.inside_fraction);
          out << fmt::format(" {:.4f} [{:.4f}, {:.4f}]{} |", v[v.size() / 2], v.front(), v.back(),
                             in);
        }
      }
      out << "\n";
    }
  }
  return out.str();
}

std::string FreeRunCsv(const FreeRunResult& result) {
  std::ostringstream out;
  int nq = 0;
  for (const auto& e : result.errors)
    nq = std::max(nq, static_cast<int>(e.rmse_per_coordinate_rad.size()));
  out << "log,plant,horizon_s,seed,rmse_rad";
  for (int i = 0; i < nq; ++i) out << ",rmse_q" << i << "_rad";
  out << ",windows,samples,diverged,inside_fraction\n";
  for (const auto& e : result.errors) {
    out << e.log << "," << e.plant << "," << e.horizon_s << "," << e.seed << ","
        << fmt::format("{:.6g}", e.rmse_rad);
    for (int i = 0; i < nq; ++i)
      out << ","
          << (i < e.rmse_per_coordinate_rad.size()
                  ? fmt::format("{:.6g}", e.rmse_per_coordinate_rad[i])
                  : "");
    out << "," << e.windows << "," << e.samples << "," << e.diverged << ",\n";
  }
  for (const auto& s : result.spreads) {
    out << s.log << "," << s.plant << ":spread," << s.horizon_s << ",,";
    for (int i = 0; i < nq; ++i) out << ",";
    out << ",," << s.scored << ",," << fmt::format("{:.4f}", s.inside_fraction) << "\n";
  }
  return out.str();
}

}  // namespace softmpc
