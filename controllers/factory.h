// Builds any controller from its type name and a YAML options node (a scenario's `controller`
// section or a file in config/controllers/). Stable API for experiments/.
//
//   type      options (defaults: config/controllers/<type>.yaml, in-class defaults mirror them)
//   robust_mpc, pressure_mpc, obstacle_mpc, joint_mpc,
//   soft_mpc                                            MpcOptions (mpc_controller.h)
//   quasi_static                                        QuasiStaticOptions
//   osc                                                 OscOptions (osc_controller.h)
//   inverse_dynamics                                    InverseDynamicsOptions
//   curvature_pid                                       CurvaturePidOptions
//   koopman_mpc                                         KoopmanMpcOptions (koopman_mpc_controller.h)
//
// `options` may be null (all defaults). If it has a `type` key it must equal `type`. Unknown
// keys, wrong types and invalid values throw ConfigError(source, key, why); an unknown type
// throws ConfigError(source, "type", …).
#pragma once

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "controllers/controller.h"
#include "model/arm_model.h"

namespace softmpc {

std::unique_ptr<Controller> MakeController(const std::string& type, const ArmModel& model,
                                           const YAML::Node& options, const std::string& source);

/// Reads the file and calls MakeController with its `type` key.
std::unique_ptr<Controller> MakeControllerFromFile(const std::filesystem::path& file,
                                                   const ArmModel& model);

/// The known controller types.
std::vector<std::string> ControllerTypes();

}  // namespace softmpc
