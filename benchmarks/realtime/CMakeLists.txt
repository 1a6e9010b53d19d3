softmpc_benchmark(realtime_benchmark SOURCES realtime_benchmark.cc
  LIBS softmpc::realtime softmpc::experiments)
target_compile_definitions(realtime_benchmark PRIVATE SOFTMPC_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(realtime_benchmark softmpc)
