softmpc_test(controllers_unit_test
  SOURCES command_limiter_test.cc options_test.cc joint_set_test.cc
          reference_detour_test.cc
          disturbance_estimator_test.cc
  LIBS softmpc::controllers softmpc::model)
softmpc_test(controllers_allocation_test
  SOURCES allocation_test.cc ${PROJECT_SOURCE_DIR}/tests/common/allocation_counter.cc
  LIBS softmpc::controllers softmpc::model)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/closed_loop_test.cc)
  softmpc_test(controllers_closed_loop_test
    SOURCES closed_loop_test.cc closed_loop.cc fallback_test.cc
    LIBS softmpc::controllers softmpc::model)
endif()
option(SOFTMPC_CONTROLLER_TESTS_WITH_CVODE "Controller closed-loop tests drive the CvodePlant" ON)
if(TARGET controllers_closed_loop_test AND TARGET softmpc_plants AND SOFTMPC_CONTROLLER_TESTS_WITH_CVODE)
  target_link_libraries(controllers_closed_loop_test PRIVATE softmpc::plants)
  target_compile_definitions(controllers_closed_loop_test PRIVATE SOFTMPC_TEST_WITH_CVODE)
endif()
if(TARGET softmpc_plants)
  softmpc_test(controllers_offset_free_test
    SOURCES offset_free_test.cc closed_loop.cc
    LIBS softmpc::controllers softmpc::model softmpc::plants)
  target_compile_definitions(controllers_offset_free_test PRIVATE SOFTMPC_TEST_WITH_CVODE)
endif()
softmpc_test(controllers_qp_dump_test
  SOURCES qp_dump_closed_loop_test.cc condensed_closed_loop_test.cc closed_loop.cc
  LIBS softmpc::controllers softmpc::model)
softmpc_test(controllers_dead_time_test
  SOURCES dead_time_test.cc closed_loop.cc
  LIBS softmpc::controllers softmpc::model)
softmpc_test(controllers_sqp_test
  SOURCES sqp_solver_test.cc
  LIBS softmpc::controllers softmpc::model)
if(TARGET softmpc_plants)
  softmpc_test(controllers_lab_test
    SOURCES lab_controllers_test.cc closed_loop.cc
    LIBS softmpc::controllers softmpc::model softmpc::plants)
  target_compile_definitions(controllers_lab_test PRIVATE SOFTMPC_TEST_WITH_CVODE)
  softmpc_test(controllers_rti_test
    SOURCES rti_closed_loop_test.cc closed_loop.cc ${PROJECT_SOURCE_DIR}/tests/common/allocation_counter.cc
    LIBS softmpc::controllers softmpc::model softmpc::plants)
  target_compile_definitions(controllers_rti_test PRIVATE SOFTMPC_TEST_WITH_CVODE)
endif()
softmpc_test(controllers_residual_test
  SOURCES residual_closed_loop_test.cc closed_loop.cc
  LIBS softmpc::controllers softmpc::model)
if(TARGET softmpc_identification)
  softmpc_test(controllers_koopman_test SOURCES koopman_mpc_test.cc
    LIBS softmpc::controllers softmpc::model softmpc::identification)
endif()
