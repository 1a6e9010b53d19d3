softmpc_test(identification_log_test SOURCES log_test.cc LIBS softmpc::identification)
softmpc_test(identification_pressure_test SOURCES pressure_fit_test.cc LIBS softmpc::identification)
softmpc_test(identification_arm_fit_test SOURCES arm_fit_test.cc LIBS softmpc::identification)
if(TARGET softmpc_plants)
  softmpc_test(identification_plant_round_trip_test SOURCES plant_round_trip_test.cc
               LIBS softmpc::identification softmpc::plants)
endif()
softmpc_test(identification_excitation_test SOURCES excitation_test.cc LIBS softmpc::identification)
softmpc_test(identification_real_data_test SOURCES real_data_test.cc LIBS softmpc::identification)
