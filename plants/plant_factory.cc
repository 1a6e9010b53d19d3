#include "plants/plant_factory.h"

#include <stdexcept>

#include "plants/bullet_plant.h"
#include "plants/cvode_plant.h"
#include "plants/options.h"

namespace softmpc {

std::unique_ptr<Plant> MakePlant(const std::string& kind, const ArmModel& controller_arm,
                                 const std::filesystem::path& options_file) {
  if (kind == CvodePlant::kName) {
    CvodePlantOptions o =
        options_file.empty() ? CvodePlantOptions{} : LoadCvodePlantOptions(options_file);
    return std::make_unique<CvodePlant>(controller_arm, o);
  }
  if (kind == BulletPlant::kName) {
    BulletPlantOptions o =
        options_file.empty() ? BulletPlantOptions{} : LoadBulletPlantOptions(options_file);
    return std::make_unique<BulletPlant>(controller_arm, o);
  }
  throw std::invalid_argument("unknown plant '" + kind + "' (expected cvode or bullet)");
}

}  // namespace softmpc
