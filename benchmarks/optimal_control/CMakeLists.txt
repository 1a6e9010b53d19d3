# qp_benchmark: the Riccati and condensed QP solvers re-solving the shipped QP dumps
# (benchmarks/data/qp_*.dump) from their recorded starting points. make_qp_dumps: writes those
# dumps from the closed loops. qp_crossover: both solvers on closed-loop QPs over the horizon.
softmpc_benchmark(qp_benchmark
  SOURCES qp_benchmark.cc
  LIBS softmpc::optimal_control)
if("controllers" IN_LIST SOFTMPC_COMPONENTS)
  add_executable(make_qp_dumps make_qp_dumps.cc ${PROJECT_SOURCE_DIR}/tests/controllers/closed_loop.cc)
  target_compile_definitions(make_qp_dumps PRIVATE SOFTMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_include_directories(make_qp_dumps PRIVATE ${PROJECT_SOURCE_DIR}/tests/controllers)
  target_link_libraries(make_qp_dumps PRIVATE softmpc::controllers softmpc::model)
  add_executable(qp_crossover qp_crossover.cc ${PROJECT_SOURCE_DIR}/tests/controllers/closed_loop.cc)
  target_compile_definitions(qp_crossover PRIVATE SOFTMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_include_directories(qp_crossover PRIVATE ${PROJECT_SOURCE_DIR}/tests/controllers)
  target_link_libraries(qp_crossover PRIVATE softmpc::controllers softmpc::model)
endif()
