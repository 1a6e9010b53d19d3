# The configuration core every library reads its files with: ConfigError, YAML files (duplicate
# keys refused, YAML <-> JSON) and the strict reader, of YAML mappings and of JSON documents.
softmpc_library(common
  SOURCES config_error.cc config_file.cc strict_reader.cc json_reader.cc coloured_noise.cc
  PUBLIC_DEPS Eigen3::Eigen yaml-cpp nlohmann_json::nlohmann_json
  PRIVATE_DEPS fmt::fmt)
