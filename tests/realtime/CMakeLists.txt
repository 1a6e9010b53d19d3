# The served loop's tests (docs/realtime.md): Transport.* (the wire schema, the decoder's
# refusals and counters, a fuzz test, ZeroMQ round trips on loopback ports chosen by the
# system), Watchdog.* (the watchdogs and the periodic loop), Serve.* and PlantServer.* (the two
# commands as processes: a served run against the simulated run, each watchdog fault, clean
# shutdown).
softmpc_test(realtime_unit_test
  SOURCES wire_test.cc watchdog_test.cc
  LIBS softmpc::realtime)
softmpc_test(realtime_serve_test
  SOURCES serve_test.cc
  LIBS softmpc::realtime softmpc::experiments)
add_dependencies(realtime_serve_test softmpc)
