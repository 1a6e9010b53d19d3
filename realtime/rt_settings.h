// Optional real-time settings of a served process: a SCHED_FIFO priority, locked memory
// (mlockall), one CPU. Each is applied only when asked for; one the system refuses is reported
// with what was asked, the system's reason and what would allow it, never silently skipped.
#pragma once

#include <string>
#include <vector>

namespace softmpc::realtime {

struct RealtimeSettings {
  int fifo_priority = 0;  ///< 1 … 99: SCHED_FIFO at this priority; 0: the default scheduler
  bool lock_memory = false;
  int cpu = -1;  ///< ≥ 0: pin the process to this CPU
};

/// Applies the settings asked for; returns one message per refusal (empty: all applied).
std::vector<std::string> ApplyRealtimeSettings(const RealtimeSettings& s);

}  // namespace softmpc::realtime
