#include "controllers/factory.h"

#include <stdexcept>

#include "controllers/curvature_pid_controller.h"
#include "controllers/inverse_dynamics_controller.h"
#include "controllers/koopman_mpc_controller.h"
#include "controllers/mpc_controller.h"
#include "controllers/osc_controller.h"
#include "controllers/quasi_static_controller.h"

namespace softmpc {

std::vector<std::string> ControllerTypes() {
  std::vector<std::string> types;
  for (const MpcVariant& v : MpcVariants()) types.push_back(v.type);
  types.push_back("quasi_static");
  types.push_back("osc");
  types.push_back("inverse_dynamics");
  types.push_back("curvature_pid");
  types.push_back("koopman_mpc");
  return types;
}

std::unique_ptr<Controller> MakeController(const std::string& type, const ArmModel& model,
                                           const YAML::Node& options, const std::string& source) {
  if (type == "quasi_static")
    return std::make_unique<QuasiStaticController>(model, LoadQuasiStaticOptions(options, source));
  if (type == "osc") return std::make_unique<OscController>(model, LoadOscOptions(options, source));
  if (type == "inverse_dynamics")
    return std::make_unique<InverseDynamicsController>(model,
                                                       LoadInverseDynamicsOptions(options, source));
  if (type == "curvature_pid") {
    try {
      return std::make_unique<CurvaturePidController>(model,
                                                      LoadCurvaturePidOptions(options, source));
    } catch (const std::invalid_argument& e) {  // a gain list that does not fit the arm
      throw ConfigError(source, "kp_pa_per_rad", e.what());
    }
  }
  if (type == "koopman_mpc")
    return std::make_unique<KoopmanMpcController>(model,
                                                  LoadKoopmanMpcOptions(options, source, model));
  if (IsMpcType(type)) {
    const MpcOptions o = LoadMpcOptions(type, model, options, source);
    if (type != "soft_mpc") return std::make_unique<MpcController>(model, o);
    try {
      return std::make_unique<MpcController>(model, o);
    } catch (const std::invalid_argument& e) {  // no joint set: the start is in an obstacle
      throw ConfigError(source, "obstacles.centres_m", e.what());
    }
  }
  std::string list;
  for (const auto& t : ControllerTypes()) list += (list.empty() ? "" : ", ") + t;
  throw ConfigError(source, "type", "expected one of {" + list + "}, got '" + type + "'");
}

std::unique_ptr<Controller> MakeControllerFromFile(const std::filesystem::path& file,
                                                   const ArmModel& model) {
  const YAML::Node node = LoadYamlFile(file);
  if (!node["type"] || !node["type"].IsScalar())
    throw ConfigError(file.string(), "type", "expected a controller type string");
  return MakeController(node["type"].as<std::string>(), model, node, file.string());
}

}  // namespace softmpc
