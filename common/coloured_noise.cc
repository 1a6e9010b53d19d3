#include "common/coloured_noise.h"

#include <cmath>
#include <random>
#include <stdexcept>

namespace softmpc {

bool ColouredNoiseOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* text) {
    if (why) *why = text;
    return false;
  };
  if (std.size() != correlation_time_s.size())
    return fail("std and correlation_time_s need one entry per channel");
  for (int i = 0; i < std.size(); ++i) {
    if (!std::isfinite(std[i]) || std[i] < 0) return fail("std must be finite and >= 0");
    if (!std::isfinite(correlation_time_s[i]) || correlation_time_s[i] <= 0)
      return fail("correlation_time_s must be finite and > 0");
  }
  if (!std::isfinite(step_s) || step_s <= 0) return fail("step_s must be finite and > 0");
  return true;
}

std::uint64_t SplitMixSeed(std::uint64_t seed, std::uint64_t index) {
  std::uint64_t z = seed + 0x9e3779b97f4a7c15ULL * (index + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

ColouredNoise::ColouredNoise(const ColouredNoiseOptions& options) : options_(options) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("ColouredNoiseOptions: " + why);
  const int n = static_cast<int>(options_.std.size());
  a_.resize(n);
  innovation_std_.resize(n);
  for (int i = 0; i < n; ++i) {
    a_[i] = std::exp(-options_.step_s / options_.correlation_time_s[i]);
    innovation_std_[i] = options_.std[i] * std::sqrt(1.0 - a_[i] * a_[i]);
  }
  Reset();
}

void ColouredNoise::Reset() {
  index_ = 0;
  std::mt19937_64 rng(SplitMixSeed(options_.seed, 0));
  std::normal_distribution<double> normal;
  value_.resize(options_.std.size());
  for (int i = 0; i < value_.size(); ++i) value_[i] = options_.std[i] * normal(rng);
}

void ColouredNoise::AdvanceTo(double t) {
  // The grid index holding at t; a hair of slack so that t = k h in floating point lands on k.
  const double k = std::floor(t / options_.step_s + 1e-9);
  if (!std::isfinite(k)) throw std::invalid_argument("ColouredNoise::AdvanceTo: non-finite time");
  const auto target = static_cast<std::int64_t>(k);
  while (index_ < target) {
    ++index_;
    std::mt19937_64 rng(SplitMixSeed(options_.seed, static_cast<std::uint64_t>(index_)));
    std::normal_distribution<double> normal;
    for (int i = 0; i < value_.size(); ++i)
      value_[i] = a_[i] * value_[i] + innovation_std_[i] * normal(rng);
  }
}

void ColouredNoise::AppendState(std::vector<double>* out) const {
  out->push_back(static_cast<double>(index_));
  for (int i = 0; i < value_.size(); ++i) out->push_back(value_[i]);
}

void ColouredNoise::ReadState(const Eigen::VectorXd& values, int* pos) {
  const int n = size();
  if (*pos < 0 || *pos + 1 + n > values.size())
    throw std::invalid_argument("ColouredNoise state: too short");
  const double index = values[*pos];
  if (!std::isfinite(index) || index < 0 || index != std::floor(index))
    throw std::invalid_argument("ColouredNoise state: bad grid index");
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(values[*pos + 1 + i]))
      throw std::invalid_argument("ColouredNoise state: non-finite value");
  index_ = static_cast<std::int64_t>(index);
  value_ = values.segment(*pos + 1, n);
  *pos += 1 + n;
}

}  // namespace softmpc
