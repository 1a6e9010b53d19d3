# The optimal-control stack the controllers are built on: the OCP, its terms and rows, and the
# back-ends (Ipopt; the structured SQP / real-time iteration on the Riccati QP), the DARE.
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
softmpc_library(optimal_control
  SOURCES solve_status.cc ocp.cc ocp_terms.cc mpc_constraints.cc ipopt_solver.cc sqp_solver.cc
          riccati_qp.cc condensed_qp.cc qp_backend.cc qp_dump.cc dare.cc
  PUBLIC_DEPS softmpc::model Eigen3::Eigen
  PRIVATE_DEPS PkgConfig::IPOPT)
