#include "identification/internal/solver_log.h"

#include <fmt/core.h>
#include <glog/logging.h>

#include <mutex>

namespace softmpc {

void SilenceSolverLogging() {
  static std::once_flag once;
  std::call_once(once, [] {
    // Only FATAL (which aborts anyway) is logged; nothing reaches stderr or a log file.
    FLAGS_minloglevel = google::GLOG_FATAL;
    FLAGS_stderrthreshold = google::GLOG_FATAL;
    FLAGS_logtostderr = false;
    FLAGS_alsologtostderr = false;
    if (!google::IsGoogleLoggingInitialized()) google::InitGoogleLogging("softmpc");
  });
}

std::string DescribeSolve(const ceres::Solver::Summary& s) {
  const int iterations = static_cast<int>(s.iterations.size()) - 1;  // iteration 0: the start
  const std::string costs =
      fmt::format("cost {:.4g} -> {:.4g}", s.initial_cost, s.final_cost);
  switch (s.termination_type) {
    case ceres::CONVERGENCE:
      return fmt::format("converged after {} iterations ({})", iterations, costs);
    case ceres::NO_CONVERGENCE:
      return fmt::format("stopped at the iteration limit after {} iterations ({})", iterations,
                         costs);
    case ceres::USER_SUCCESS:
      return fmt::format("stopped after {} iterations ({})", iterations, costs);
    default:
      break;
  }
  if (s.initial_cost < 0 || iterations <= 0)
    return "failed: the model could not be evaluated at the starting point (a residual is not "
           "finite)";
  return fmt::format("failed after {} iterations ({}): the model could not be evaluated", iterations,
                     costs);
}

}  // namespace softmpc
