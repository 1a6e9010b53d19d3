// A process-wide stop request: the closed loop checks it between control steps and the suite
// between runs, and a requested stop ends them with Cancelled. Setting it is async-signal-safe,
// so a SIGINT handler may (ScopedSigintStop: how Python's run() and suite() stop at Ctrl-C
// within a control step instead of when the whole run has ended).
#pragma once

#include <csignal>
#include <stdexcept>
#include <string>

namespace softmpc {

void RequestStop() noexcept;
bool StopRequested() noexcept;
void ClearStop() noexcept;

/// What a stopped run or suite throws.
struct Cancelled : std::runtime_error {
  Cancelled() : std::runtime_error("interrupted (a stop was requested)") {}

 protected:
  explicit Cancelled(const std::string& what) : std::runtime_error(what) {}
};

/// The exit status of a suite's worker process that stopped because a stop was requested (it
/// is not a failed run).
inline constexpr int kWorkerStoppedExit = 130;

/// Throws Cancelled when a stop was requested.
inline void ThrowIfStopRequested() {
  if (StopRequested()) throw Cancelled();
}

/// While alive, SIGINT requests a stop instead of what it did before (restored on destruction).
/// Clears a stale request when constructed. Forked suite workers inherit it.
class ScopedSigintStop {
 public:
  ScopedSigintStop();
  ~ScopedSigintStop();
  ScopedSigintStop(const ScopedSigintStop&) = delete;
  ScopedSigintStop& operator=(const ScopedSigintStop&) = delete;

 private:
  struct sigaction previous_ {};
  bool installed_ = false;
};

}  // namespace softmpc
