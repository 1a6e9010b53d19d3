# The optimal-control stack on its own (no controller): terms, rows and back-ends on small OCPs,
# the DARE, the Riccati and condensed QPs against dense KKT solves, soft rows against closed
# forms.
softmpc_test(optimal_control_unit_test
  SOURCES dare_test.cc ocp_terms_test.cc
  LIBS softmpc::optimal_control softmpc::model)
softmpc_test(optimal_control_qp_test
  SOURCES riccati_qp_test.cc stage_kernels_test.cc
          ${PROJECT_SOURCE_DIR}/tests/common/allocation_counter.cc
  LIBS softmpc::optimal_control)
softmpc_test(optimal_control_soft_rows_test
  SOURCES soft_rows_test.cc
  LIBS softmpc::optimal_control)
softmpc_test(optimal_control_qp_dump_test
  SOURCES qp_dump_test.cc
  LIBS softmpc::optimal_control)
softmpc_test(optimal_control_condensed_qp_test
  SOURCES condensed_qp_test.cc ${PROJECT_SOURCE_DIR}/tests/common/allocation_counter.cc
  LIBS softmpc::optimal_control)
