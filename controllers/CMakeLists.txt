softmpc_library(controllers
  SOURCES command_limiter.cc ik.cc reachability.cc disturbance_estimator.cc tube_stability.cc mpc_controller.cc quasi_static_controller.cc factory.cc
          mpc_options.cc joint_set.cc
          reference_detour.cc task_space.cc osc_controller.cc inverse_dynamics_controller.cc
          curvature_pid_controller.cc koopman_mpc_controller.cc
  PUBLIC_DEPS softmpc::common softmpc::model softmpc::optimal_control Eigen3::Eigen yaml-cpp
  PRIVATE_DEPS fmt::fmt)
