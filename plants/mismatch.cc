#include "plants/mismatch.h"

namespace softmpc {

ArmParams PlantArmParams(const ArmParams& controller_arm, const MismatchOptions& mismatch) {
  std::string why;
  if (!mismatch.IsValid(&why)) throw ConfigError("<plant options>", "mismatch", why);
  ArmParams p = mismatch.arm_file.empty() ? controller_arm : LoadArmParams(mismatch.arm_file);
  for (SegmentParams& s : p.segments) {
    s.stiffness_nm_per_rad *= mismatch.stiffness_scale;
    s.damping_nms_per_rad *= mismatch.damping_scale;
    s.mass_kg *= mismatch.mass_scale;
    s.connector_mass_kg *= mismatch.mass_scale;
    s.actuation_gain_nm_per_pa *= mismatch.actuation_scale;
  }
  return p;
}

ArmModel PlantArmModel(const ArmModel& controller_arm, const MismatchOptions& mismatch) {
  const bool identity = mismatch.arm_file.empty() && mismatch.stiffness_scale == 1 &&
                        mismatch.damping_scale == 1 && mismatch.mass_scale == 1 &&
                        mismatch.actuation_scale == 1;
  if (identity) return controller_arm;
  const std::string source =
      mismatch.arm_file.empty() ? "<scaled controller arm>" : mismatch.arm_file;
  return ArmModel::FromParams(PlantArmParams(controller_arm.params(), mismatch), source);
}

}  // namespace softmpc
