// The plant's own arm: the controller's arm, or another arm file, with scale factors applied
// (MismatchOptions).
#pragma once

#include "model/arm_model.h"
#include "plants/options.h"

namespace softmpc {

/// Loads mismatch.arm_file if set (else copies `controller_arm`), then multiplies every
/// segment's stiffness, damping, segment and connector mass, and actuation gain by the scales.
/// Throws ConfigError on an invalid result or a bad arm file.
ArmParams PlantArmParams(const ArmParams& controller_arm, const MismatchOptions& mismatch);
ArmModel PlantArmModel(const ArmModel& controller_arm, const MismatchOptions& mismatch);

}  // namespace softmpc
