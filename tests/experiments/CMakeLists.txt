softmpc_test(experiments_test
  SOURCES test_reference.cc test_scenario.cc test_metrics.cc test_runner.cc test_suite.cc
    test_safety.cc test_failures.cc test_faults.cc test_workers.cc
  LIBS softmpc::experiments yaml-cpp fmt::fmt)

# End-to-end tests of the softmpc binary and the real plants/controllers, when this build has them.
if(TARGET softmpc AND TARGET softmpc_plants AND TARGET softmpc_controllers)
  softmpc_test(experiments_cli_test
    SOURCES test_cli.cc test_real_runs.cc test_cli_issue16.cc test_loop_monitor.cc
    LIBS softmpc::experiments softmpc::reports nlohmann_json::nlohmann_json fmt::fmt)
  add_dependencies(experiments_cli_test softmpc)
endif()


# Issue 16: seeded, time-bounded fuzz test of the arm, scenario and log readers (forked cases).
if(TARGET softmpc_plants AND TARGET softmpc_controllers AND TARGET softmpc_identification
   AND TARGET softmpc_reports)
  softmpc_test(experiments_fuzz_test
    SOURCES fuzz_test.cc
    LIBS softmpc::experiments softmpc::identification softmpc::reports fmt::fmt)
endif()
