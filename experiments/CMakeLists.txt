# Scenarios, the closed-loop runner, metrics and suites (docs/design.md "Experiments").
set(SOFTMPC_GIT_REVISION_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/experiments/git_revision.h)
add_custom_target(softmpc_git_revision
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_CURRENT_SOURCE_DIR} -DOUT=${SOFTMPC_GIT_REVISION_HEADER}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/git_revision.cmake
  BYPRODUCTS ${SOFTMPC_GIT_REVISION_HEADER}
  COMMENT "Recording the git revision")

set(experiments_sources scenario.cc scenario_paths.cc scenario_overrides.cc
    reference.cc reference_io.cc suite_config.cc run_log.cc runner.cc metrics.cc output.cc
    suite_runner.cc builtin_components.cc work_limits.cc faults.cc loop_monitor.cc
    cancellation.cc)
set(experiments_private_deps yaml-cpp fmt::fmt)
# The real plants and controllers, and the log reader (identification: initial from_log), when
# this build has them.
foreach(lib plants controllers identification)
  if(TARGET softmpc_${lib})
    list(APPEND experiments_private_deps softmpc::${lib})
    string(TOUPPER ${lib} upper)
    list(APPEND experiments_defs SOFTMPC_HAVE_${upper}=1)
  endif()
endforeach()
# The free-run check replays logs on the plants (identification, linked above, reads and
# smooths the logs).
if(TARGET softmpc_plants AND TARGET softmpc_identification)
  list(APPEND experiments_sources free_run.cc)
endif()
# The controller-replay check feeds a controller a log's states (the log reader and smoothing).
if(TARGET softmpc_identification)
  list(APPEND experiments_sources controller_replay.cc)
endif()

softmpc_library(experiments
  SOURCES ${experiments_sources}
  PUBLIC_DEPS softmpc::common softmpc::model Eigen3::Eigen nlohmann_json::nlohmann_json yaml-cpp
  PRIVATE_DEPS ${experiments_private_deps})
add_dependencies(softmpc_experiments softmpc_git_revision)
target_include_directories(softmpc_experiments PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_definitions(softmpc_experiments PRIVATE ${experiments_defs}
  SOFTMPC_VERSION="${PROJECT_VERSION}" SOFTMPC_BUILD_TYPE="${CMAKE_BUILD_TYPE}"
  SOFTMPC_COMPILER_ID="${CMAKE_CXX_COMPILER_ID}" SOFTMPC_COMPILER_VERSION="${CMAKE_CXX_COMPILER_VERSION}")
