#include "identification/excitation.h"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

namespace softmpc {

const char* ToString(ExcitationKind kind) {
  switch (kind) {
    case ExcitationKind::kSteps: return "steps";
    case ExcitationKind::kChirp: return "chirp";
    case ExcitationKind::kMultisine: return "multisine";
  }
  return "?";
}

ExcitationKind ParseExcitationKind(const std::string& name) {
  if (name == "steps") return ExcitationKind::kSteps;
  if (name == "chirp") return ExcitationKind::kChirp;
  if (name == "multisine") return ExcitationKind::kMultisine;
  throw std::invalid_argument("excitation kind '" + name +
                              "': expected steps, chirp or multisine");
}

bool ExcitationOptions::IsValid(std::string* why) const {
  if (!(duration_s > 0)) return *why = "duration_s must be > 0", false;
  if (!(sample_time_s > 0 && sample_time_s < duration_s))
    return *why = "sample_time_s must be in (0, duration_s)", false;
  if (!std::isfinite(duration_s) || duration_s / sample_time_s > kMaxExcitationSamples)
    return *why = fmt::format("duration_s / sample_time_s = {:.3g} samples, more than the {:.0e} "
                              "an excitation may have",
                              duration_s / sample_time_s, kMaxExcitationSamples),
           false;
  if (!(p_low_pa >= 0 && p_high_pa > p_low_pa))
    return *why = "need 0 <= p_low_pa < p_high_pa", false;
  if (!(max_rate_pa_per_s > 0)) return *why = "max_rate_pa_per_s must be > 0", false;
  if (!(fade_s >= 0 && 2 * fade_s < duration_s))
    return *why = "fade_s must be >= 0 and 2 fade_s < duration_s", false;
  if (!(f_min_hz > 0 && f_max_hz >= f_min_hz)) return *why = "need 0 < f_min_hz <= f_max_hz", false;
  if (f_max_hz > 0.5 / sample_time_s) return *why = "f_max_hz above the Nyquist frequency", false;
  if (num_sines < 1) return *why = "num_sines must be >= 1", false;
  if (!(hold_min_s > 0 && hold_max_s >= hold_min_s))
    return *why = "need 0 < hold_min_s <= hold_max_s", false;
  return true;
}

ExcitationSchedule MakeExcitation(int num_chambers, const ExcitationOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument("ExcitationOptions: " + why);
  if (num_chambers < 3 || num_chambers % 3 != 0)
    throw std::invalid_argument("MakeExcitation: num_chambers must be a positive multiple of 3");
  const int n = static_cast<int>(std::floor(o.duration_s / o.sample_time_s + 1e-9)) + 1;
  const double pi = std::numbers::pi;
  const double mid = 0.5 * (o.p_low_pa + o.p_high_pa), amp = 0.5 * (o.p_high_pa - o.p_low_pa);
  ExcitationSchedule s;
  s.time = Eigen::VectorXd::LinSpaced(n, 0.0, (n - 1) * o.sample_time_s);
  s.pressures.resize(n, num_chambers);
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int c = 0; c < num_chambers; ++c) {
    Eigen::VectorXd x(n);  // normalised signal in [−1, 1]
    switch (o.kind) {
      case ExcitationKind::kSteps: {
        double level = 0, until = 0;
        for (int k = 0; k < n; ++k) {
          if (s.time[k] >= until) {
            level = 2 * unit(rng) - 1;
            until = s.time[k] + o.hold_min_s + (o.hold_max_s - o.hold_min_s) * unit(rng);
          }
          x[k] = level;
        }
        break;
      }
      case ExcitationKind::kChirp: {
        const double phase0 = 2 * pi * (c % 3) / 3.0 + 2 * pi * (c / 3) / 7.0;
        const double rate = (o.f_max_hz - o.f_min_hz) / o.duration_s;
        for (int k = 0; k < n; ++k) {
          const double t = s.time[k];
          x[k] = std::sin(2 * pi * (o.f_min_hz * t + 0.5 * rate * t * t) + phase0);
        }
        break;
      }
      case ExcitationKind::kMultisine: {
        std::vector<double> f(o.num_sines), ph(o.num_sines);
        for (int i = 0; i < o.num_sines; ++i) {
          const double a = o.num_sines == 1 ? 0.0 : double(i) / (o.num_sines - 1);
          f[i] = o.f_min_hz * std::pow(o.f_max_hz / o.f_min_hz, a) * (0.97 + 0.06 * unit(rng));
          ph[i] = 2 * pi * unit(rng);
        }
        for (int k = 0; k < n; ++k) {
          double v = 0;
          for (int i = 0; i < o.num_sines; ++i) v += std::sin(2 * pi * f[i] * s.time[k] + ph[i]);
          x[k] = v;
        }
        const double peak = x.cwiseAbs().maxCoeff();
        if (peak > 0) x /= peak;
        break;
      }
    }
    // Fade in and out (raised cosine), then limits and the rate limiter.
    double p = o.p_low_pa;
    for (int k = 0; k < n; ++k) {
      const double t = s.time[k], T = s.time[n - 1];
      double fade = 1;
      if (o.fade_s > 0) {
        if (t < o.fade_s) fade = 0.5 - 0.5 * std::cos(pi * t / o.fade_s);
        if (T - t < o.fade_s) fade = std::min(fade, 0.5 - 0.5 * std::cos(pi * (T - t) / o.fade_s));
      }
      // Around the rest pressure p_low: target = p_low + fade · (mid + amp x − p_low).
      double target = o.p_low_pa + fade * (mid + amp * x[k] - o.p_low_pa);
      if (k == n - 1) target = o.p_low_pa;
      target = std::clamp(target, o.p_low_pa, o.p_high_pa);
      const double dmax = o.max_rate_pa_per_s * o.sample_time_s;
      if (k > 0) p += std::clamp(target - p, -dmax, dmax);
      else p = o.p_low_pa;
      s.pressures(k, c) = std::clamp(p, o.p_low_pa, o.p_high_pa);
    }
  }
  return s;
}

bool CheckExcitation(const ExcitationSchedule& s, const ExcitationOptions& o, std::string* why) {
  const double tol = 1e-9 * std::max(1.0, o.p_high_pa);
  for (int k = 0; k < s.pressures.rows(); ++k) {
    for (int c = 0; c < s.pressures.cols(); ++c) {
      const double p = s.pressures(k, c);
      if (!std::isfinite(p) || p < o.p_low_pa - tol || p > o.p_high_pa + tol) {
        *why = fmt::format("sample {} chamber {}: {} Pa outside [{}, {}]", k, c, p, o.p_low_pa,
                           o.p_high_pa);
        return false;
      }
      if (k > 0) {
        const double rate = (p - s.pressures(k - 1, c)) / (s.time[k] - s.time[k - 1]);
        if (std::abs(rate) > o.max_rate_pa_per_s * (1 + 1e-9)) {
          *why = fmt::format("sample {} chamber {}: rate {} Pa/s beyond {}", k, c, rate,
                             o.max_rate_pa_per_s);
          return false;
        }
      }
    }
  }
  return true;
}

}  // namespace softmpc
