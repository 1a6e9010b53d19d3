#include "realtime/watchdog.h"

#include <stdexcept>

namespace softmpc::realtime {

Watchdog::Watchdog(std::int64_t timeout_ns) : timeout_ns_(timeout_ns) {
  if (timeout_ns <= 0) throw std::invalid_argument("Watchdog: the timeout must be > 0");
}

void Watchdog::Feed(std::int64_t event_ns) {
  if (!armed_ || event_ns > last_ns_) last_ns_ = event_ns;
  armed_ = true;
}

bool Watchdog::Check(std::int64_t now_ns) {
  const bool stale = armed_ && now_ns - last_ns_ > timeout_ns_;
  if (stale && !expired_) {
    ++trips_;
    trip_ns_ = now_ns;
  }
  expired_ = stale;
  return expired_;
}

}  // namespace softmpc::realtime
