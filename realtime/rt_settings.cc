#include "realtime/rt_settings.h"

#include <fmt/core.h>
#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace softmpc::realtime {

std::vector<std::string> ApplyRealtimeSettings(const RealtimeSettings& s) {
  std::vector<std::string> refused;
  if (s.cpu >= 0) {
    const long cpus = sysconf(_SC_NPROCESSORS_ONLN);
    cpu_set_t set;
    CPU_ZERO(&set);
    if (s.cpu >= CPU_SETSIZE || (cpus > 0 && s.cpu >= cpus)) {
      refused.push_back(fmt::format("--rt-cpu {}: this system has CPUs 0 … {}", s.cpu, cpus - 1));
    } else {
      CPU_SET(s.cpu, &set);
      if (sched_setaffinity(0, sizeof set, &set) != 0)
        refused.push_back(fmt::format("--rt-cpu {}: sched_setaffinity refused: {} (the CPU may "
                                      "be outside this process's cpuset)",
                                      s.cpu, std::strerror(errno)));
    }
  }
  if (s.lock_memory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    refused.push_back(fmt::format("--rt-lock-memory: mlockall refused: {} (needs CAP_IPC_LOCK "
                                  "or a large enough RLIMIT_MEMLOCK, ulimit -l)",
                                  std::strerror(errno)));
  }
  if (s.fifo_priority != 0) {
    const int lo = sched_get_priority_min(SCHED_FIFO), hi = sched_get_priority_max(SCHED_FIFO);
    if (s.fifo_priority < lo || s.fifo_priority > hi) {
      refused.push_back(
          fmt::format("--rt-fifo {}: SCHED_FIFO priorities are {} … {}", s.fifo_priority, lo, hi));
    } else {
      sched_param p{};
      p.sched_priority = s.fifo_priority;
      if (sched_setscheduler(0, SCHED_FIFO, &p) != 0)
        refused.push_back(fmt::format("--rt-fifo {}: sched_setscheduler(SCHED_FIFO) refused: {} "
                                      "(needs CAP_SYS_NICE or an rtprio limit, ulimit -r; a "
                                      "container may forbid it)",
                                      s.fifo_priority, std::strerror(errno)));
    }
  }
  return refused;
}

}  // namespace softmpc::realtime
