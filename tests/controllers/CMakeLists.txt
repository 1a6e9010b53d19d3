softmpc_test(controllers_unit_test
  SOURCES dare_test.cc ocp_terms_test.cc command_limiter_test.cc options_test.cc
  LIBS softmpc::controllers softmpc::model)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/closed_loop_test.cc)
  softmpc_test(controllers_closed_loop_test
    SOURCES closed_loop_test.cc closed_loop.cc
    LIBS softmpc::controllers softmpc::model)
endif()
