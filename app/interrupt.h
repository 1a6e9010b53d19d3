// Ctrl-C on the commands that run (run, suite, paper): the first SIGINT asks the runs to stop
// (experiments/cancellation.h: each run ends between control steps, the suite ends and reaps its
// workers and removes what they had begun, the finished runs stay) and says so on stderr; a
// second SIGINT ends the process at once (SIGINT's default action). main() then reports the
// SuiteInterrupted the suite throws: what was kept and the command that continues it
// (--resume), exit status 130.
#pragma once

#include <signal.h>
#include <unistd.h>

#include "experiments/cancellation.h"

namespace softmpc::app {

namespace interrupt_detail {
inline pid_t g_main_pid = 0;  // the command's own process: forked workers say nothing

extern "C" inline void OnSigint(int) {
  if (StopRequested()) {  // the second Ctrl-C: end now
    ::signal(SIGINT, SIG_DFL);
    ::raise(SIGINT);
    return;
  }
  RequestStop();
  if (::getpid() == g_main_pid) {
    static const char kSay[] =
        "\nsoftmpc: interrupted: stopping the runs (Ctrl-C again to end at once)\n";
    [[maybe_unused]] const ssize_t n = ::write(STDERR_FILENO, kSay, sizeof kSay - 1);
  }
}
}  // namespace interrupt_detail

/// While alive, SIGINT requests a stop as above (the previous disposition restored after).
class CliInterrupt {
 public:
  CliInterrupt() {
    ClearStop();
    interrupt_detail::g_main_pid = ::getpid();
    struct sigaction action {};
    action.sa_handler = interrupt_detail::OnSigint;
    sigemptyset(&action.sa_mask);
    action.sa_flags = 0;  // no SA_RESTART: a blocking wait returns EINTR and looks at the flag
    installed_ = ::sigaction(SIGINT, &action, &previous_) == 0;
  }
  ~CliInterrupt() {
    if (installed_) ::sigaction(SIGINT, &previous_, nullptr);
  }
  CliInterrupt(const CliInterrupt&) = delete;
  CliInterrupt& operator=(const CliInterrupt&) = delete;

 private:
  struct sigaction previous_ {};
  bool installed_ = false;
};

}  // namespace softmpc::app
