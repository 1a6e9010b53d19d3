softmpc_benchmark(controllers_benchmark
  SOURCES controllers_benchmark.cc ${PROJECT_SOURCE_DIR}/tests/controllers/closed_loop.cc
  LIBS softmpc::controllers softmpc::model)
target_include_directories(controllers_benchmark PRIVATE ${PROJECT_SOURCE_DIR}/tests/controllers)
