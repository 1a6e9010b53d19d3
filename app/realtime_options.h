// Options `softmpc serve` and `softmpc plant-server` share: the real-time settings (--rt-*)
// and the wire faults injected on what the command sends (--drop, --duplicate, --corrupt,
// --delay).
#pragma once

#include <fmt/core.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>

#include "app/cli_checks.h"
#include "realtime/rt_settings.h"
#include "realtime/transport.h"

namespace softmpc::app {

inline void AddRealtimeOptions(CLI::App* cmd, realtime::RealtimeSettings* rt,
                               realtime::WireFaults* faults, const std::string& sent) {
  cmd->add_option("--rt-fifo", rt->fifo_priority,
                  "Run under SCHED_FIFO at this priority (1-99; default: the normal scheduler); "
                  "refused where not permitted")
      ->check(IntegerIn(1, 99))
      ->default_str("");
  cmd->add_flag("--rt-lock-memory", rt->lock_memory,
                "Lock the process's memory (mlockall); refused where not permitted");
  cmd->add_option("--rt-cpu", rt->cpu, "Pin the process to this CPU (default: not pinned)")
      ->check(IntegerIn(0))
      ->default_str("");
  cmd->add_option("--drop", faults->drop, "Fault: drop each " + sent + " with this probability")
      ->check(NumberIn(0, 1));
  cmd->add_option("--duplicate", faults->duplicate,
                  "Fault: send each " + sent + " twice with this probability")
      ->check(NumberIn(0, 1));
  cmd->add_option("--corrupt", faults->corrupt,
                  "Fault: flip one bit of each " + sent + " with this probability")
      ->check(NumberIn(0, 1));
  cmd->add_option("--delay", faults->delay_s, "Fault: send every " + sent + " this late (s)")
      ->check(NumberIn(0, 10));
  cmd->add_option("--fault-seed", faults->seed, "Seed of the wire faults' random draws");
}

/// Applies the settings asked for; prints each refusal and returns false if any.
inline bool ApplyRealtimeOrExplain(const realtime::RealtimeSettings& rt, const char* command) {
  const auto refused = realtime::ApplyRealtimeSettings(rt);
  for (const auto& why : refused) fmt::print(stderr, "softmpc {}: {}\n", command, why);
  if (!refused.empty())
    fmt::print(stderr, "softmpc {}: not started (drop the refused --rt-* options to run "
                       "without them)\n", command);
  return refused.empty();
}

}  // namespace softmpc::app
