// A watchdog on the monotonic clock: fed with the time of each fresh event (a measurement's
// capture time on the controller's side, a command's arrival on the plant server's), it is
// expired when the last one is older than its timeout. It arms at the first feed: before it,
// nothing has been seen to go stale (the plant server holds the initial pressures until the
// first command).
#pragma once

#include <cstdint>

namespace softmpc::realtime {

class Watchdog {
 public:
  /// timeout_ns > 0; throws std::invalid_argument otherwise.
  explicit Watchdog(std::int64_t timeout_ns);
  void Feed(std::int64_t event_ns);
  /// Updates the state at `now_ns` and returns whether it is expired (armed and the last
  /// event older than the timeout). A change from fresh to expired counts as a trip and records
  /// `now_ns` as its time.
  bool Check(std::int64_t now_ns);
  bool armed() const { return armed_; }
  bool expired() const { return expired_; }
  long trips() const { return trips_; }
  std::int64_t last_event_ns() const { return last_ns_; }
  std::int64_t last_trip_ns() const { return trip_ns_; }
  std::int64_t timeout_ns() const { return timeout_ns_; }

 private:
  std::int64_t timeout_ns_;
  std::int64_t last_ns_ = 0, trip_ns_ = 0;
  bool armed_ = false, expired_ = false;
  long trips_ = 0;
};

}  // namespace softmpc::realtime
