// Safe excitation schedules for identification: chamber-pressure commands that stay inside the
// pressure limits and a per-chamber rate limit, so they can be run open loop on a plant (or the
// real arm) as they are.
//
// Schedule layout: time (N, s, uniform sample_time_s from 0), pressures (N×nc, Pa), chamber j of
// segment s in column 3s + j. Every schedule starts at p_low_pa, fades its signal in over
// fade_s, and fades out to p_low_pa over the last fade_s, so runs start and end at rest.
#pragma once

#include <Eigen/Core>
#include <string>

namespace softmpc {

enum class ExcitationKind {
  kSteps,      ///< random levels held for random durations (per chamber, independent)
  kChirp,      ///< linear chirp f_min → f_max; chamber j of a segment phase-shifted by 2πj/3
  kMultisine,  ///< sum of log-spaced sines with random phases (per chamber, independent)
};
const char* ToString(ExcitationKind kind);
/// "steps", "chirp", "multisine"; throws std::invalid_argument otherwise.
ExcitationKind ParseExcitationKind(const std::string& name);

/// Hard bound on the samples of one schedule (the schedule's index is an int).
constexpr double kMaxExcitationSamples = 1e8;

struct ExcitationOptions {
  ExcitationKind kind = ExcitationKind::kMultisine;
  double duration_s = 20.0;
  double sample_time_s = 0.01;
  double p_low_pa = 0.0;            ///< lower pressure limit (and rest pressure)
  double p_high_pa = 50000.0;       ///< upper pressure limit (≤ the arm's p_max)
  double max_rate_pa_per_s = 3e5;   ///< |ṗ| limit per chamber, enforced by a rate limiter
  double fade_s = 0.5;
  double f_min_hz = 0.1, f_max_hz = 3.0;  ///< chirp sweep / multisine band
  int num_sines = 10;
  double hold_min_s = 0.2, hold_max_s = 1.2;  ///< step hold times
  unsigned seed = 1;
  bool IsValid(std::string* why) const;
};

struct ExcitationSchedule {
  Eigen::VectorXd time;
  Eigen::MatrixXd pressures;
};

/// Builds the schedule for `num_chambers` chambers (a multiple of 3). Deterministic in seed.
ExcitationSchedule MakeExcitation(int num_chambers, const ExcitationOptions& options);

/// True if every command is finite, within [p_low, p_high] and every step within the rate limit
/// (with a relative tolerance of 1e-9); otherwise why says which sample and chamber broke it.
bool CheckExcitation(const ExcitationSchedule& schedule, const ExcitationOptions& options,
                     std::string* why);

}  // namespace softmpc
