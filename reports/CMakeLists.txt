# Comparison tables and plots from run logs.
softmpc_library(reports
  SOURCES report.cc paper.cc workflow.cc gnuplot.cc arm_pictures.cc html.cc sweep_plot.cc
          sim_to_real.cc learned.cc
  PUBLIC_DEPS softmpc::experiments
  PRIVATE_DEPS fmt::fmt nlohmann_json::nlohmann_json softmpc::controllers softmpc::plants)
