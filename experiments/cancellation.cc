#include "experiments/cancellation.h"

#include <atomic>

namespace softmpc {
namespace {

std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the stop flag is set from a signal handler");

extern "C" void RequestStopOnSignal(int) { g_stop.store(true, std::memory_order_relaxed); }

}  // namespace

void RequestStop() noexcept { g_stop.store(true, std::memory_order_relaxed); }
bool StopRequested() noexcept { return g_stop.load(std::memory_order_relaxed); }
void ClearStop() noexcept { g_stop.store(false, std::memory_order_relaxed); }

ScopedSigintStop::ScopedSigintStop() {
  ClearStop();
  struct sigaction action {};
  action.sa_handler = RequestStopOnSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;  // no SA_RESTART: a blocking wait returns EINTR and looks at the flag
  installed_ = ::sigaction(SIGINT, &action, &previous_) == 0;
}

ScopedSigintStop::~ScopedSigintStop() {
  if (installed_) ::sigaction(SIGINT, &previous_, nullptr);
}

}  // namespace softmpc
