// Sensor model shared by the plants: holds the last sample of the true frames and pressures,
// takes a new one when due (every Measure() after time advanced, or at a fixed rate), and adds
// Gaussian noise from a std::mt19937_64 seeded by a hash of (seed, sample index).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "plants/options.h"
#include "plants/plant.h"

namespace softmpc {

class Sensor {
 public:
  /// Throws std::invalid_argument if !options.IsValid().
  Sensor(const SensorOptions& options, int num_frames, int num_chambers, int nq);

  /// Forgets every sample (the next Due() is true).
  void Reset();
  /// Whether a new sample is due at time t: never sampled, or (rate 0) t differs from the last
  /// sample's time, or (rate r > 0) t has reached the next multiple of 1/r.
  bool Due(double t) const;
  /// The buffer a plant writes the true values into before Sample() (sized at construction).
  Measurement& truth() { return truth_; }
  /// Copies truth() into the held measurement with noise; truth().time_s is the sample time.
  void Sample();
  const Measurement& measurement() const { return held_; }

  void AppendState(std::vector<double>* out) const;
  void ReadState(const Eigen::VectorXd& values, int* pos);

 private:
  SensorOptions options_;
  Measurement truth_, held_;
  bool sampled_ = false;
  double next_time_ = 0;
  std::uint64_t index_ = 0;
};

}  // namespace softmpc
