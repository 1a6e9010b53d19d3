softmpc_test(experiments_test
  SOURCES test_reference.cc test_scenario.cc test_metrics.cc test_runner.cc test_suite.cc
  LIBS softmpc::experiments yaml-cpp fmt::fmt)
