softmpc_benchmark(model_benchmark SOURCES model_benchmark.cc LIBS softmpc::model)
softmpc_benchmark(residual_benchmark SOURCES residual_benchmark.cc LIBS softmpc::model)
