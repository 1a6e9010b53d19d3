softmpc_test(identification_log_test SOURCES log_test.cc LIBS softmpc::identification)
softmpc_test(identification_pressure_test SOURCES pressure_fit_test.cc LIBS softmpc::identification)
softmpc_test(identification_arm_fit_test SOURCES arm_fit_test.cc LIBS softmpc::identification)
if(TARGET softmpc_plants)
  softmpc_test(identification_plant_round_trip_test SOURCES plant_round_trip_test.cc
               LIBS softmpc::identification softmpc::plants)
  softmpc_test(identification_twin_file_test SOURCES twin_file_test.cc
               LIBS softmpc::identification softmpc::plants)
endif()
softmpc_test(identification_excitation_test SOURCES excitation_test.cc LIBS softmpc::identification)
softmpc_test(identification_twin_fit_test SOURCES twin_fit_test.cc
             LIBS softmpc::identification softmpc::common)
softmpc_test(identification_residual_fit_test SOURCES residual_fit_test.cc
             LIBS softmpc::identification)
softmpc_test(identification_koopman_fit_test SOURCES koopman_fit_test.cc
             LIBS softmpc::identification)
softmpc_test(identification_real_data_test SOURCES real_data_test.cc LIBS softmpc::identification)
if(TARGET softmpc)
  softmpc_test(identification_cli_test SOURCES identify_cli_test.cc LIBS softmpc::identification)
  target_compile_definitions(identification_cli_test PRIVATE SOFTMPC_EXE="$<TARGET_FILE:softmpc>")
  add_dependencies(identification_cli_test softmpc)
endif()
