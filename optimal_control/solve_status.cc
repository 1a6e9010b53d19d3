#include "optimal_control/solve_status.h"

namespace softmpc {

const char* ToString(SolveStatus status) {
  switch (status) {
    case SolveStatus::kSolved: return "solved";
    case SolveStatus::kAcceptable: return "acceptable";
    case SolveStatus::kIterationLimit: return "iteration_limit";
    case SolveStatus::kTimeLimit: return "time_limit";
    case SolveStatus::kInfeasible: return "infeasible";
    case SolveStatus::kNumericalFailure: return "numerical_failure";
    case SolveStatus::kInvalidInput: return "invalid_input";
    case SolveStatus::kNotRun: return "not_run";
  }
  return "unknown";
}

}  // namespace softmpc
