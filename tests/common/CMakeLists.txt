# The configuration core (common/): its reader on its own.
softmpc_test(strict_reader_test SOURCES strict_reader_test.cc LIBS softmpc::common yaml-cpp)
