find_package(SUNDIALS REQUIRED CONFIG)
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet-float64)

softmpc_library(plants
  SOURCES plant.cc plant_core.cc options.cc actuator.cc sensor.cc estimator.cc mismatch.cc
          cvode_plant.cc bullet_plant.cc twin_plant.cc plant_factory.cc
  PUBLIC_DEPS softmpc::common softmpc::model Eigen3::Eigen
  PRIVATE_DEPS yaml-cpp fmt::fmt SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared
               SUNDIALS::sunmatrixdense_shared SUNDIALS::sunlinsoldense_shared PkgConfig::BULLET)
