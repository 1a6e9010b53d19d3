softmpc_test(identification_log_test SOURCES log_test.cc LIBS softmpc::identification)
softmpc_test(identification_pressure_test SOURCES pressure_fit_test.cc LIBS softmpc::identification)
softmpc_test(identification_arm_fit_test SOURCES arm_fit_test.cc LIBS softmpc::identification)
