# The configuration core (common/): its reader on its own, and every config family read through
# it by the real loaders, when this build has them.
softmpc_test(strict_reader_test SOURCES strict_reader_test.cc LIBS softmpc::common yaml-cpp)
if(TARGET softmpc_experiments AND TARGET softmpc_controllers AND TARGET softmpc_plants)
  softmpc_test(config_core_test SOURCES config_core_test.cc
    LIBS softmpc::experiments softmpc::controllers softmpc::plants softmpc::model yaml-cpp)
endif()
softmpc_test(coloured_noise_test SOURCES coloured_noise_test.cc LIBS softmpc::common)
