#include "plants/sensor.h"

#include <cmath>
#include <random>
#include <stdexcept>

namespace softmpc {
namespace {
// Sample times are compared on the grid k/rate with this slack (in units of the period).
constexpr double kGridSlack = 1e-9;

// The generator's seed for one sample: splitmix64 of (seed, index), so samples draw
// independent streams and a restored plant (same index) draws the same noise.
std::uint64_t SampleSeed(std::uint64_t seed, std::uint64_t index) {
  std::uint64_t z = seed + 0x9e3779b97f4a7c15ULL * (index + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
}  // namespace

Sensor::Sensor(const SensorOptions& options, int num_frames, int num_chambers, int nq)
    : options_(options) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("SensorOptions: " + why);
  for (Measurement* m : {&truth_, &held_}) {
    m->frames.assign(num_frames, Eigen::Isometry3d::Identity());
    m->chamber_pressures = Eigen::VectorXd::Zero(num_chambers);
    m->q_true = Eigen::VectorXd::Zero(nq);
    m->dq_true = Eigen::VectorXd::Zero(nq);
  }
}

void Sensor::Reset() {
  sampled_ = false;
  next_time_ = 0;
  index_ = 0;
}

bool Sensor::Due(double t) const {
  if (!sampled_) return true;
  if (options_.rate_hz == 0) return t != held_.time_s;
  return t >= next_time_ - kGridSlack / options_.rate_hz;
}

void Sensor::Sample() {
  held_.time_s = truth_.time_s;
  held_.frames = truth_.frames;
  held_.chamber_pressures = truth_.chamber_pressures;
  held_.q_true = truth_.q_true;
  held_.dq_true = truth_.dq_true;
  const bool noisy = options_.position_noise_m > 0 || options_.rotation_noise_rad > 0 ||
                     options_.pressure_noise_pa > 0;
  if (noisy) {
    std::mt19937_64 rng(SampleSeed(options_.seed, index_));
    std::normal_distribution<double> normal(0.0, 1.0);
    for (Eigen::Isometry3d& f : held_.frames) {
      Eigen::Vector3d dp, dr;
      for (int i = 0; i < 3; ++i) dp[i] = options_.position_noise_m * normal(rng);
      for (int i = 0; i < 3; ++i) dr[i] = options_.rotation_noise_rad * normal(rng);
      f.translation() += dp;
      const double angle = dr.norm();
      if (angle > 0)
        f.linear() = f.linear() * Eigen::AngleAxisd(angle, dr / angle).toRotationMatrix();
    }
    for (int j = 0; j < held_.chamber_pressures.size(); ++j) {
      held_.chamber_pressures[j] += options_.pressure_noise_pa * normal(rng);
    }
  }
  ++index_;
  sampled_ = true;
  if (options_.rate_hz > 0) {
    next_time_ = (std::floor(held_.time_s * options_.rate_hz + kGridSlack) + 1) / options_.rate_hz;
  }
}

void Sensor::AppendState(std::vector<double>* out) const {
  out->push_back(sampled_ ? 1 : 0);
  out->push_back(next_time_);
  out->push_back(static_cast<double>(index_));
  out->push_back(held_.time_s);
  for (const Eigen::Isometry3d& f : held_.frames) {
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) out->push_back(f.matrix()(i, j));
  }
  for (const Eigen::VectorXd* v : {&held_.chamber_pressures, &held_.q_true, &held_.dq_true}) {
    out->insert(out->end(), v->data(), v->data() + v->size());
  }
}

void Sensor::ReadState(const Eigen::VectorXd& values, int* pos) {
  auto take = [&]() {
    if (*pos >= values.size()) throw std::invalid_argument("sensor state truncated");
    return values[(*pos)++];
  };
  sampled_ = take() != 0;
  next_time_ = take();
  index_ = static_cast<std::uint64_t>(take());
  held_.time_s = take();
  for (Eigen::Isometry3d& f : held_.frames) {
    f.setIdentity();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) f.matrix()(i, j) = take();
  }
  for (Eigen::VectorXd* v : {&held_.chamber_pressures, &held_.q_true, &held_.dq_true}) {
    for (int i = 0; i < v->size(); ++i) (*v)[i] = take();
  }
}

}  // namespace softmpc
