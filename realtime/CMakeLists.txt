# The served loop (docs/realtime.md): the wire schema, the ZeroMQ transport (cppzmq), the
# periodic loop on the monotonic clock, the watchdogs, and the two sides `softmpc serve` and
# `softmpc plant-server`. Built only when libzmq (pkg-config libzmq) and cppzmq's zmq.hpp are
# there (Debian: libzmq3-dev cppzmq-dev).
pkg_check_modules(ZMQ QUIET IMPORTED_TARGET libzmq)
find_path(CPPZMQ_INCLUDE_DIR zmq.hpp)
if(NOT ZMQ_FOUND OR NOT CPPZMQ_INCLUDE_DIR)
  message(STATUS "softmpc: realtime/ (serve, plant-server) not built: needs libzmq and cppzmq "
                 "(install libzmq3-dev cppzmq-dev)")
  return()
endif()
softmpc_library(realtime
  SOURCES wire.cc transport.cc periodic_loop.cc watchdog.cc rt_settings.cc served_controller.cc
          plant_server.cc
  PUBLIC_DEPS softmpc::experiments Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE_DEPS PkgConfig::ZMQ fmt::fmt yaml-cpp)
target_include_directories(softmpc_realtime PRIVATE ${CPPZMQ_INCLUDE_DIR})
