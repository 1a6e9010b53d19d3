softmpc_test(plants_unit_test
  SOURCES actuator_test.cc estimator_test.cc options_test.cc plant_factory_test.cc
          plant_state_codec_test.cc sensor_test.cc
  LIBS softmpc::plants softmpc::model yaml-cpp)
softmpc_test(cvode_plant_test SOURCES cvode_plant_test.cc LIBS softmpc::plants softmpc::model)
softmpc_test(bullet_plant_test SOURCES bullet_plant_test.cc LIBS softmpc::plants softmpc::model)
softmpc_test(plant_agreement_test SOURCES plant_agreement_test.cc LIBS softmpc::plants softmpc::model)
# Runs the `softmpc simulate` command end to end.
softmpc_test(simulate_command_test SOURCES simulate_command_test.cc LIBS softmpc::model)
add_dependencies(simulate_command_test softmpc)
# Counts every malloc of its process: its own binary.
softmpc_test(plants_allocation_test SOURCES allocation_test.cc
  ${PROJECT_SOURCE_DIR}/tests/common/allocation_counter.cc LIBS softmpc::plants softmpc::model)
softmpc_test(twin_plant_test SOURCES twin_plant_test.cc LIBS softmpc::plants softmpc::model yaml-cpp)
