softmpc_benchmark(plant_benchmark SOURCES plant_benchmark.cc LIBS softmpc::plants softmpc::model)
