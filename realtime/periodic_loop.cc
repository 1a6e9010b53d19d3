#include "realtime/periodic_loop.h"

#include <time.h>

#include <cerrno>
#include <stdexcept>

#include "realtime/transport.h"

namespace softmpc::realtime {

PeriodicLoop::PeriodicLoop(std::int64_t period_ns) : period_ns_(period_ns) {
  if (period_ns <= 0) throw std::invalid_argument("PeriodicLoop: the period must be > 0");
}

void PeriodicLoop::Start(std::int64_t start_ns) {
  start_ns_ = start_ns;
  tick_ = 0;
  misses_ = 0;
}

std::int64_t PeriodicLoop::WaitNext(std::int64_t* late_ns) {
  std::int64_t next = tick_ + 1;
  const std::int64_t now = MonotonicNs();
  const std::int64_t due = start_ns_ + next * period_ns_;
  if (now > due) {
    // The work of this step ran past the next deadline (or more): skip to the first ahead.
    const std::int64_t ahead = (now - start_ns_) / period_ns_ + 1;
    misses_ += static_cast<long>(ahead - next);
    next = ahead;
  }
  const std::int64_t deadline = start_ns_ + next * period_ns_;
  timespec ts{};
  ts.tv_sec = deadline / 1'000'000'000;
  ts.tv_nsec = deadline % 1'000'000'000;
  const int rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
  if (rc == EINTR) return -1;
  tick_ = next;
  if (late_ns != nullptr) *late_ns = MonotonicNs() - deadline;
  return tick_;
}

}  // namespace softmpc::realtime
