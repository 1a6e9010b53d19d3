softmpc_test(model_test
  SOURCES kinematics_test.cc dynamics_test.cc actuation_test.cc linear_model_test.cc
          loader_test.cc allocation_test.cc obstacle_test.cc residual_model_test.cc ${PROJECT_SOURCE_DIR}/tests/common/allocation_counter.cc
  LIBS softmpc::model orocos-kdl)
