// A periodic loop on the monotonic clock: clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) to
// absolute deadlines t_0 + k·T, so the period does not drift with the work done in it. A step
// whose work runs past the next deadline is a deadline miss: the deadlines that passed are
// skipped (counted as misses) and the loop continues at the next one still ahead.
#pragma once

#include <cstdint>

namespace softmpc::realtime {

class PeriodicLoop {
 public:
  /// period_ns > 0; throws std::invalid_argument otherwise.
  explicit PeriodicLoop(std::int64_t period_ns);
  /// Tick 0 at `start_ns` (CLOCK_MONOTONIC, ns).
  void Start(std::int64_t start_ns);
  /// Sleeps until the next deadline not yet passed; returns its tick index (ticks skipped by a
  /// miss are not returned). `late_ns` (optional): how late the wake was (ns, ≥ 0 normally).
  /// Returns -1 if the sleep was interrupted by a signal (call again to continue).
  std::int64_t WaitNext(std::int64_t* late_ns = nullptr);
  std::int64_t tick() const { return tick_; }
  std::int64_t deadline_ns() const { return start_ns_ + tick_ * period_ns_; }
  std::int64_t period_ns() const { return period_ns_; }
  /// Deadlines missed since Start (the ticks skipped).
  long misses() const { return misses_; }

 private:
  std::int64_t period_ns_;
  std::int64_t start_ns_ = 0;
  std::int64_t tick_ = 0;
  long misses_ = 0;
};

}  // namespace softmpc::realtime
