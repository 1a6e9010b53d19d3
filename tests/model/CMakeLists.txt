softmpc_test(model_test
  SOURCES kinematics_test.cc dynamics_test.cc actuation_test.cc linear_model_test.cc
          loader_test.cc allocation_test.cc
  LIBS softmpc::model orocos-kdl)
