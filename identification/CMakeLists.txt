find_package(Ceres REQUIRED)
softmpc_library(identification
  SOURCES log.cc pressure_fit.cc smoothing.cc simulation.cc arm_fit.cc excitation.cc solver_log.cc
          residual_correlation.cc twin_fit.cc residual_fit.cc koopman_fit.cc
  PUBLIC_DEPS softmpc::model Eigen3::Eigen
  PRIVATE_DEPS Ceres::ceres fmt::fmt softmpc::common yaml-cpp)
