# The cluster path against a real Slurm: a single-node Slurm brought up on this machine runs
# scripts/slurm_suite.sh (a job array of shards and a merge job), compared with the unsharded
# suite (slurm_test.sh says what it checks). Skipped (77), saying why, when not root or without
# slurm-wlm and munge (scripts/setup.sh installs them), or when the daemons cannot start.
if(TARGET softmpc AND TARGET softmpc_experiments AND TARGET softmpc_reports)
  add_test(NAME cluster.slurm_suite
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.sh ${PROJECT_SOURCE_DIR}
            $<TARGET_FILE:softmpc>)
  set_tests_properties(cluster.slurm_suite PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77
    PROCESSORS 2 LABELS cluster)
else()
  message(STATUS "softmpc: cluster.slurm_suite not registered (needs the experiments and reports)")
endif()
