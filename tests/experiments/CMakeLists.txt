softmpc_test(experiments_test
  SOURCES reference_test.cc scenario_test.cc metrics_test.cc runner_test.cc suite_test.cc
    safety_test.cc failures_test.cc faults_test.cc workers_test.cc output_safety_test.cc
  LIBS softmpc::experiments yaml-cpp fmt::fmt)

# End-to-end tests of the softmpc binary and the real plants/controllers, when this build has them.
if(TARGET softmpc AND TARGET softmpc_plants AND TARGET softmpc_controllers)
  softmpc_test(experiments_cli_test
    SOURCES cli_test.cc real_runs_test.cc cli_safety_test.cc loop_monitor_test.cc
    LIBS softmpc::experiments softmpc::reports nlohmann_json::nlohmann_json fmt::fmt)
  add_dependencies(experiments_cli_test softmpc)
endif()


# Seeded, time-bounded fuzz test of the arm, scenario and log readers (forked cases).
if(TARGET softmpc_plants AND TARGET softmpc_controllers AND TARGET softmpc_identification
   AND TARGET softmpc_reports)
  softmpc_test(experiments_fuzz_test
    SOURCES fuzz_test.cc
    LIBS softmpc::experiments softmpc::identification softmpc::reports fmt::fmt)
endif()

# The free-run check on the real logs, when this build has the plants and the log reader.
if(TARGET softmpc_plants AND TARGET softmpc_identification)
  softmpc_test(free_run_test SOURCES free_run_test.cc
    LIBS softmpc::experiments softmpc::identification softmpc::plants softmpc::model yaml-cpp)
endif()

# Recorded references and runs started from a log, through the runner with the real components.
if(TARGET softmpc_plants AND TARGET softmpc_controllers AND TARGET softmpc_identification)
  softmpc_test(experiments_recorded_test
    SOURCES recorded_reference_test.cc
    LIBS softmpc::experiments softmpc::identification nlohmann_json::nlohmann_json fmt::fmt)
endif()

# The controller-replay check: closed loops on the cvode plant replayed through the controllers.
if(TARGET softmpc_plants AND TARGET softmpc_controllers AND TARGET softmpc_identification)
  softmpc_test(controller_replay_test SOURCES controller_replay_test.cc
    LIBS softmpc::experiments softmpc::identification softmpc::plants softmpc::controllers yaml-cpp)
endif()
