// How a solve ended: what every OcpSolver back-end returns (ocp.h) and what a controller reports
// in its stats (controllers/controller.h).
#pragma once

namespace softmpc {

enum class SolveStatus {
  kSolved,
  kAcceptable,
  kIterationLimit,
  kTimeLimit,
  kInfeasible,
  kNumericalFailure,
  kInvalidInput,
  kNotRun,
};
const char* ToString(SolveStatus status);

}  // namespace softmpc
