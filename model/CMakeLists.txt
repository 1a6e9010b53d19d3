softmpc_library(model
  SOURCES arm_model.cc arm_params_io.cc kinematics.cc dynamics.cc linear_model.cc actuation.cc
          statics.cc inspection.cc obstacle.cc residual_model.cc matrix_yaml.cc
          koopman_model.cc
  PUBLIC_DEPS softmpc::common Eigen3::Eigen
  PRIVATE_DEPS orocos-kdl yaml-cpp fmt::fmt)
