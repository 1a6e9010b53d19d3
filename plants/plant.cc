#include "plants/plant.h"

namespace softmpc {

const char* ToString(StepStatus status) {
  switch (status) {
    case StepStatus::kOk:
      return "ok";
    case StepStatus::kIntegratorFailure:
      return "integrator_failure";
    case StepStatus::kCommandRejected:
      return "command_rejected";
  }
  return "unknown";
}

}  // namespace softmpc
