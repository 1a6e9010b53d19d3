softmpc_benchmark(model_benchmark SOURCES model_benchmark.cc LIBS softmpc::model)
