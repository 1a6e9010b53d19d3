// Ceres inside softmpc: its own logging (glog) silenced, its outcome in softmpc's words. Internal
// to identification/ (the .cc files that run Ceres; not installed).
//
// Ceres logs through glog: warnings such as "Step failed to evaluate" on every trial step whose
// simulation blew up, errors such as SuiteSparseQR's "R = nullptr", and before
// InitGoogleLogging a line saying so, all on stderr and naming no file of the user's. The fits
// call SilenceSolverLogging() before they solve and report each solve with DescribeSolve.
#pragma once

#include <ceres/ceres.h>

#include <string>

namespace softmpc {

/// Initialises glog once for the process, if nobody else has, with nothing below FATAL logged
/// anywhere (no stderr lines, no log files). Thread-safe; cheap after the first call.
void SilenceSolverLogging();

/// A solve's outcome as a sentence: "converged after 12 iterations (cost 1.5e+05 -> 2.1e+04)",
/// "stopped at the iteration limit after 5 iterations (...)", or why it failed ("the model
/// could not be evaluated at the starting point: a residual is not finite").
std::string DescribeSolve(const ceres::Solver::Summary& summary);

}  // namespace softmpc
