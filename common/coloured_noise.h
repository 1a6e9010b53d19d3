// Coloured (Ornstein-Uhlenbeck) noise on a fixed time grid, reproducible from a seed and
// restorable from its state: the one definition of the twin's unexplained motion, shared by the
// plant that applies it (plants/twin_plant.h) and the fit that sizes it
// (identification/twin_fit.h).
//
// Each of n channels is a stationary first-order Gauss-Markov process of standard deviation σ_i
// and correlation time τ_i, sampled on the grid t_k = k·h and held over [t_k, t_k+1):
//
//   d_{k+1} = a_i d_k + σ_i √(1 − a_i²) n_k,   a_i = exp(−h/τ_i),   n_k ~ N(0, 1),
//
// which is the exact discretisation of dd = −d/τ dt + σ √(2/τ) dW. d_0 is drawn from the
// stationary law N(0, σ²). n_k comes from a std::mt19937_64 seeded by splitmix64(seed, k), so
// the value at grid index k depends only on (seed, k, the previous value): a process restored to
// (k, d_k) continues exactly as the original. The autocorrelation at lag m·h is a_i^m.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace softmpc {

struct ColouredNoiseOptions {
  Eigen::VectorXd std;                 ///< σ per channel (≥ 0)
  Eigen::VectorXd correlation_time_s;  ///< τ per channel (> 0)
  double step_s = 0.01;                ///< grid step h (> 0)
  std::uint64_t seed = 1;
  bool IsValid(std::string* why) const;
};

/// splitmix64 of (seed, index): independent generator seeds per grid index and per stream.
std::uint64_t SplitMixSeed(std::uint64_t seed, std::uint64_t index);

class ColouredNoise {
 public:
  /// Throws std::invalid_argument if !options.IsValid(). Starts at index 0 with a stationary draw.
  explicit ColouredNoise(const ColouredNoiseOptions& options);

  int size() const { return static_cast<int>(value_.size()); }
  const ColouredNoiseOptions& options() const { return options_; }
  /// The grid index k of the value held now (it holds over [k h, (k + 1) h)).
  std::int64_t index() const { return index_; }
  /// d_k, held over [k h, (k + 1) h).
  const Eigen::VectorXd& value() const { return value_; }
  /// Restarts at index 0 with the stationary draw of the seed.
  void Reset();
  /// Moves on to the grid index that holds at time t (t ≥ index()·h; a t on a grid point belongs
  /// to the interval it starts). Never goes back.
  void AdvanceTo(double t);
  /// The next grid time after the current value's start: (index() + 1)·h.
  double NextChange() const { return static_cast<double>(index_ + 1) * options_.step_s; }

  /// State: index, then the n values (1 + n numbers).
  void AppendState(std::vector<double>* out) const;
  /// Reads what AppendState wrote at *pos; advances *pos. Throws std::invalid_argument on a
  /// malformed state (wrong size, negative index, non-finite value).
  void ReadState(const Eigen::VectorXd& values, int* pos);

 private:
  ColouredNoiseOptions options_;
  Eigen::VectorXd a_, innovation_std_, value_;
  std::int64_t index_ = 0;
};

}  // namespace softmpc
