softmpc_test(reports_test
  SOURCES report_test.cc sim_to_real_test.cc learned_test.cc
  LIBS softmpc::reports softmpc::experiments fmt::fmt)

# Pictures of the arm and the HTML report. Real short runs (CVODE, quasi-static), so
# only when this build has the plants and controllers. Registered as reports.<Suite>.<Test>.
if(TARGET softmpc_plants AND TARGET softmpc_controllers)
  add_executable(arm_pictures_test arm_pictures_test.cc)
  target_compile_definitions(arm_pictures_test PRIVATE ${SOFTMPC_TEST_DEFS})
  target_compile_options(arm_pictures_test PRIVATE -Wall -Wextra)
  target_link_libraries(arm_pictures_test PRIVATE softmpc::reports softmpc::experiments
    softmpc::model fmt::fmt GTest::gtest GTest::gtest_main GTest::gmock)
  gtest_discover_tests(arm_pictures_test TEST_PREFIX reports. DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT 300)
endif()
