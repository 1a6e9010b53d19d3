// Watchdog.*: the watchdogs (realtime/watchdog.h) and the periodic loop's deadline misses
// (realtime/periodic_loop.h).
#include <gtest/gtest.h>

#include "realtime/periodic_loop.h"
#include "realtime/rt_settings.h"
#include "realtime/transport.h"
#include "realtime/watchdog.h"

namespace softmpc::realtime {
namespace {

constexpr std::int64_t kMs = 1'000'000;

TEST(Watchdog, NotArmedUntilTheFirstEvent) {
  Watchdog w(100 * kMs);
  EXPECT_FALSE(w.Check(10'000 * kMs));
  EXPECT_FALSE(w.armed());
  EXPECT_EQ(w.trips(), 0);
}

TEST(Watchdog, ExpiresOnlyAfterTheTimeoutAndCountsEachTripOnce) {
  Watchdog w(100 * kMs);
  w.Feed(1000 * kMs);
  EXPECT_FALSE(w.Check(1000 * kMs));
  EXPECT_FALSE(w.Check(1100 * kMs));  // exactly the timeout: still fresh
  EXPECT_TRUE(w.Check(1100 * kMs + 1));
  EXPECT_TRUE(w.Check(1500 * kMs));
  EXPECT_EQ(w.trips(), 1);
  EXPECT_EQ(w.last_trip_ns(), 1100 * kMs + 1);
  w.Feed(1490 * kMs);  // a fresh event ends it
  EXPECT_FALSE(w.Check(1500 * kMs));
  EXPECT_TRUE(w.Check(1700 * kMs));
  EXPECT_EQ(w.trips(), 2);
}

TEST(Watchdog, AnOlderEventDoesNotRefreshIt) {
  Watchdog w(100 * kMs);
  w.Feed(1000 * kMs);
  w.Feed(900 * kMs);  // a late message captured earlier
  EXPECT_EQ(w.last_event_ns(), 1000 * kMs);
  EXPECT_TRUE(w.Check(1101 * kMs));
}

TEST(Watchdog, RefusesANonPositiveTimeout) {
  EXPECT_THROW(Watchdog(0), std::invalid_argument);
  EXPECT_THROW(PeriodicLoop(0), std::invalid_argument);
}

// The periodic loop: ticks advance one by one while the work fits the period; work longer
// than the period skips the deadlines it ran past and counts them as misses. (No timing is
// asserted: 6 ms of work in a 2 ms period passes at least two deadlines however the process is
// scheduled.)
TEST(Watchdog, PeriodicLoopCountsTheDeadlinesAStepRanPast) {
  PeriodicLoop loop(2 * kMs);
  loop.Start(MonotonicNs());
  std::int64_t late = -1;
  const std::int64_t first = loop.WaitNext(&late);
  EXPECT_GE(first, 1);
  EXPECT_GE(late, 0);
  const long before = loop.misses();
  const std::int64_t busy_until = MonotonicNs() + 6 * kMs;
  while (MonotonicNs() < busy_until) {
  }
  const std::int64_t after = loop.WaitNext(&late);
  EXPECT_GE(loop.misses() - before, 2);
  EXPECT_EQ(after - first - 1, loop.misses() - before);  // the skipped ticks are the misses
  EXPECT_GE(MonotonicNs(), loop.deadline_ns());
}

}  // namespace
}  // namespace softmpc::realtime

namespace softmpc::realtime {
namespace {

// A real-time setting the system cannot honour is refused with what was asked and why, never
// skipped silently; nothing asked, nothing refused.
TEST(Serve, RefusesARealtimeSettingTheSystemDoesNotAllowAndSaysWhy) {
  EXPECT_TRUE(ApplyRealtimeSettings({}).empty());
  RealtimeSettings rt;
  rt.cpu = 100000;
  const std::vector<std::string> refused = ApplyRealtimeSettings(rt);
  ASSERT_EQ(refused.size(), 1u);
  EXPECT_NE(refused[0].find("--rt-cpu 100000"), std::string::npos) << refused[0];
  EXPECT_NE(refused[0].find("this system has CPUs 0"), std::string::npos) << refused[0];
  rt = {};
  rt.fifo_priority = 1000;  // outside SCHED_FIFO's range
  const std::vector<std::string> fifo = ApplyRealtimeSettings(rt);
  ASSERT_EQ(fifo.size(), 1u);
  EXPECT_NE(fifo[0].find("SCHED_FIFO priorities are"), std::string::npos) << fifo[0];
}

}  // namespace
}  // namespace softmpc::realtime
