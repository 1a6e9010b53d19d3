softmpc_test(reports_test
  SOURCES test_report.cc
  LIBS softmpc::reports softmpc::experiments fmt::fmt)
