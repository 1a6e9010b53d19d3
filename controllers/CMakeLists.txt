pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
softmpc_library(controllers
  SOURCES controller.cc dare.cc ocp.cc ocp_terms.cc mpc_constraints.cc
          command_limiter.cc ik.cc reachability.cc disturbance_estimator.cc tube_stability.cc mpc_controller.cc quasi_static_controller.cc factory.cc
          mpc_options.cc ipopt_solver.cc joint_set.cc sqp_solver.cc riccati_qp.cc
          reference_detour.cc task_space.cc osc_controller.cc inverse_dynamics_controller.cc
          curvature_pid_controller.cc
  PUBLIC_DEPS softmpc::common softmpc::model Eigen3::Eigen yaml-cpp
  PRIVATE_DEPS PkgConfig::IPOPT fmt::fmt)
