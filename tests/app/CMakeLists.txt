# Command-line behaviour of the softmpc executable. Each case: arguments, expected outcome, and
# regexes the output must match.
function(softmpc_cli_test name outcome args regexes)
  add_test(NAME app.${name} COMMAND ${CMAKE_COMMAND}
    "-DCMD=$<TARGET_FILE:softmpc>;${args}"
    -DEXPECT_FAIL=$<STREQUAL:${outcome},fail>
    "-DEXPECT_REGEX=${regexes}"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_command.cmake)
endfunction()

softmpc_cli_test(model_straight_tip ok "model;--q;0,0,0,0"
  "tip = \\[0.000000, 0.000000, -0.290000\\] m")
softmpc_cli_test(model_json_keys ok "model;--q;0.3,0.1,-0.2,0.4;--json"
  "\"tip\";\"B\";\"c\";\"g\";\"K\";\"D\";\"A\";\"Ad\";\"Bd\";\"wd\";\"frames\"")
softmpc_cli_test(model_wrong_count fail "model;--q;0.1,0.2,0.3"
  "expected 4 comma-separated values")
softmpc_cli_test(model_nan fail "model;--q;0.1,nan,0.3,0.4" "'nan' is not finite")
softmpc_cli_test(model_not_a_number fail "model;--q;0.1,abc,0.3,0.4" "'abc' is not a number")
softmpc_cli_test(model_bad_dq fail "model;--q;0,0,0,0;--dq;1,2" "--dq: expected 4")
softmpc_cli_test(model_bad_ts fail "model;--q;0,0,0,0;--ts;-1" "--ts")
softmpc_cli_test(model_missing_arm fail "model;--arm;/nonexistent.yaml;--q;0,0,0,0" "file not found")
# softmpc animate (issue 15): a bad run directory is refused naming what is missing.
softmpc_cli_test(animate_not_a_directory fail "animate;/nonexistent/run"
  "error: /nonexistent/run: not a directory")
softmpc_cli_test(animate_no_meta fail "animate;${PROJECT_SOURCE_DIR}/config"
  "config: no meta.json \\(not a run directory")
softmpc_cli_test(animate_bad_view fail "animate;${PROJECT_SOURCE_DIR}/config;--view;yz"
  "--view: yz not in")
