# Command-line behaviour of the softmpc executable. Each case: arguments, expected outcome, and
# regexes the output must match (every one of them; a regex holds no ';').
function(softmpc_cli_test name outcome args)
  add_test(NAME app.${name} COMMAND ${CMAKE_COMMAND}
    "-DCMD=$<TARGET_FILE:softmpc>;${args}"
    -DEXPECT_FAIL=$<STREQUAL:${outcome},fail>
    "-DEXPECT_REGEX=${ARGN}"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_command.cmake)
endfunction()

# The same with the exit status exactly `rc` (0 ok, 1 an error, 2 a usage or configuration
# error, 3 a run incomplete; README.md): softmpc_cli_exit(name rc args REGEX... [REJECT REGEX...]),
# every REGEX matched and none after REJECT.
function(softmpc_cli_exit name rc args)
  cmake_parse_arguments(PARSE_ARGV 3 cli "" "" "REJECT")
  add_test(NAME app.${name} COMMAND ${CMAKE_COMMAND}
    "-DCMD=$<TARGET_FILE:softmpc>;${args}"
    -DEXPECT_RC=${rc}
    "-DEXPECT_REGEX=${cli_UNPARSED_ARGUMENTS}"
    "-DREJECT_REGEX=${cli_REJECT}"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_command.cmake)
endfunction()

# Usage errors (CLI11's parser and the commands' own checks alike): "softmpc: error: ", the flag
# and the allowed range or values, where the help is, exit status 2 (CLI11's own 105/106/109 are
# not softmpc's). --help and --version exit 0 and show every default and the exit statuses.
softmpc_cli_exit(usage_unknown_command 2 "nope"
  "^softmpc: error: 'nope' is not a softmpc command \\(commands: animate, [^\n]*run, [^\n]*suite\\)"
  "softmpc: see 'softmpc --help'")
softmpc_cli_exit(usage_unknown_option 2 "model;--q;0,0,0,0;--bogus"
  "^softmpc: error: The following argument was not expected: --bogus"
  "softmpc: see 'softmpc model --help'")
softmpc_cli_exit(usage_missing_value 2 "model;--q"
  "^softmpc: error: --q: 1 required TEXT missing" "softmpc: see 'softmpc model --help'")
softmpc_cli_exit(usage_missing_required 2 "model"
  "^softmpc: error: --q is required" "softmpc: see 'softmpc model --help'")
softmpc_cli_exit(usage_frames_zero 2 "animate;${PROJECT_SOURCE_DIR}/config;--frames;0"
  "^softmpc: error: --frames: must be an integer >= 1, got '0'\n" "softmpc: see 'softmpc animate --help'"
  REJECT "not in range" "0\\.000000")
softmpc_cli_exit(usage_view_not_a_view 2 "animate;${PROJECT_SOURCE_DIR}/config;--view;yz"
  "^softmpc: error: --view: yz not in \\{3d,xz,xy\\}")
softmpc_cli_exit(usage_not_a_number 2 "model;--q;0,0,0,0;--ts;abc"
  "^softmpc: error: --ts: expected a number, got 'abc'" REJECT "Could not convert")
# A command's own check of a flag's value is a usage error too (it was exit 1).
softmpc_cli_exit(usage_model_q_count 2 "model;--q;0.1,0.2,0.3"
  "^softmpc: error: --q: expected 4 comma-separated values")
softmpc_cli_exit(help_exit_0 0 "model;--help" "--arm TEXT +Arm YAML file \\(default: config/arms/sopra.yaml\\)"
  "--ts FLOAT +Sample time of the discretisation \\(s\\) \\(default: 0.0666667\\)"
  "Exit status: 0 success. 1 an error. 2 a usage or configuration error")
softmpc_cli_exit(help_animate_defaults 0 "animate;--help"
  "--view \\{3d,xz,xy\\} +3d, xz \\(side\\) or xy \\(from above\\) \\(default: 3d\\)"
  "--frames INT >= 1 +GIF frames at most \\(default: 120\\)"
  "--instants INT >= 1 +Panels of the still strip \\(default: 4\\)"
  REJECT "=120" "INT:POSITIVE")

# identify's option checks name the flag, not the library's struct field, before any work.
set(valve_log ${PROJECT_SOURCE_DIR}/data/sopra/valve_step_log.csv)
softmpc_cli_test(identify_flag_huber fail
  "identify;--fit;pressure;--log;${valve_log};--out;${CMAKE_CURRENT_BINARY_DIR}/never.yaml;--huber;-1"
  "--huber: must be > 0")
softmpc_cli_test(identify_flag_horizon fail
  "identify;--fit;dynamics;--log;${valve_log};--out;${CMAKE_CURRENT_BINARY_DIR}/never.yaml;--horizon;0"
  "--horizon: must be > 0")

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
softmpc_cli_test(model_q_beyond_a_turn fail "model;--q;1e308,0,0,0" "--q: entry 0 is 1e\\+308 rad")
softmpc_cli_test(model_dq_absurd fail "model;--q;0,0,0,0;--dq;0,0,1e9,0" "--dq: entry 2")
softmpc_cli_test(model_missing_arm fail "model;--arm;/nonexistent.yaml;--q;0,0,0,0" "file not found")
# softmpc animate: a bad run directory is refused naming what is missing.
softmpc_cli_test(animate_not_a_directory fail "animate;/nonexistent/run"
  "error: /nonexistent/run: not a directory")
softmpc_cli_test(animate_no_meta fail "animate;${PROJECT_SOURCE_DIR}/config"
  "config: no meta.json \\(not a run directory")
softmpc_cli_test(animate_bad_view fail "animate;${PROJECT_SOURCE_DIR}/config;--view;yz"
  "--view: yz not in")

# The first day, tried as a new user would: --version, list, per-run overrides and their errors
# (named as the user wrote them), the chamber numbering of simulate (a full build's commands).
if(NOT TARGET softmpc_reports OR NOT TARGET softmpc_identification)
  return()
endif()
set(circle ${PROJECT_SOURCE_DIR}/config/scenarios/circle.yaml)
set(never ${CMAKE_CURRENT_BINARY_DIR}/never_written)
softmpc_cli_test(version ok "--version" "^softmpc ${PROJECT_VERSION}")
softmpc_cli_test(list_scenarios ok "list;scenarios"
  "config/scenarios/ files \\(from [^\n]*/share/softmpc/config/scenarios\\)"
  "config/scenarios/circle.yaml +The paper's circle")
softmpc_cli_test(list_controllers ok "list;controllers"
  "robust_mpc +task-space tracking" "soft_mpc +robust_mpc \\+ soft joint set"
  "quasi_static +the paper's baseline: IK" "osc +the lab's operational-space control"
  "inverse_dynamics +the lab's task-space inverse dynamics" "curvature_pid +the lab's PID"
  "koopman_mpc +Koopman MPC: tip tracking on a lifted linear model"
  "config/controllers/pressure_mpc.yaml +Pressure-state MPC")
softmpc_cli_test(list_plants ok "list;plants" "plant types" "cvode +CvodePlant" "bullet +BulletPlant"
  "twin +TwinPlant" "config/plants/estimator.yaml +StateEstimator")
# --plant twin: the shipped twin (its options file and the identified arm it names) on a scenario
# whose model has the real arm's chamber order.
softmpc_cli_test(run_plant_twin ok
  "run;${PROJECT_SOURCE_DIR}/config/scenarios/robust_circle.yaml;--out;${CMAKE_CURRENT_BINARY_DIR}/run_plant_twin;--force;--plant;twin;--duration;2"
  "robust_circle on twin" "plant failures \\(runs\\) \\| 0")
softmpc_cli_test(list_all ok "list" "config/scenarios/ files" "config/suites/ files"
  "config/suites/paper_circle.yaml +Figure .circle." "controller types" "plant types"
  "config/arms/ files" "config/arms/sopra.yaml +SoPrA")
softmpc_cli_test(list_unknown_kind fail "list;nope" "nope not in")
softmpc_cli_test(run_set_unknown_key fail
  "run;${circle};--out;${never};--set;reference.perod_s=5"
  "--set reference.perod_s=5 \\(on [^\n]*circle.yaml\\): 'reference.perod_s': unknown key")
softmpc_cli_test(run_set_unknown_option fail
  "run;${circle};--out;${never};--set;controller.options.horizn=15"
  "--set controller.options.horizn=15 \\(on [^\n]*circle.yaml\\): 'controller.options.horizn'")
softmpc_cli_test(run_set_unknown_plant_option fail
  "run;${circle};--out;${never};--plant;bullet;--set;plant.options.link_per_segment=4"
  "--set plant.options.link_per_segment=4 \\(on [^\n]*circle.yaml\\): 'plant.options.link_per_segment'")
softmpc_cli_test(run_set_not_a_scenario_key fail "run;${circle};--out;${never};--set;foo.bar=1"
  "--set foo.bar=1: 'foo.bar': 'foo' is not a scenario key --set can set")
softmpc_cli_test(run_set_seed fail "run;${circle};--out;${never};--set;seed=3"
  "'seed' is not a scenario key --set can set")
softmpc_cli_test(run_set_no_value fail "run;${circle};--out;${never};--set;duration_s="
  "--set duration_s=: 'duration_s': no value")
softmpc_cli_test(run_set_no_equals fail "run;${circle};--out;${never};--set;duration_s"
  "expected KEY=VALUE")
softmpc_cli_test(run_set_bad_type fail "run;${circle};--out;${never};--set;reference.radius_m=big"
  "--set reference.radius_m=big \\(on [^\n]*\\): 'reference.radius_m': expected a number")
softmpc_cli_test(run_plant_unknown fail "run;${circle};--out;${never};--plant;mujoco"
  "--plant mujoco: unknown plant type \\(plant types: cvode, bullet, twin\\)")
softmpc_cli_test(run_duration_negative fail "run;${circle};--out;${never};--duration;-1"
  "--duration -1 \\(on [^\n]*circle.yaml\\): 'duration_s': ")
softmpc_cli_test(suite_set_unknown_key fail
  "suite;${PROJECT_SOURCE_DIR}/config/suites/demo_seeds.yaml;--out;${never};--set;reference.perod_s=5"
  "--set reference.perod_s=5 \\(on [^\n]*\\.yaml\\): 'reference.perod_s': unknown key")
softmpc_cli_test(paper_duration_negative fail "paper;--only;circle;--out;${never};--duration;0"
  "--duration 0 \\(on [^\n]*circle.yaml\\): 'duration_s'")
# Chambers are numbered from 0 on the command line, as in the CSV columns p_cmd0_Pa...
softmpc_cli_test(simulate_pressures_numbered_from_0 fail "simulate;--pressures;0,0,0,0,0,70000"
  "--pressures: chamber pressure 5 = 70000 Pa is outside")
softmpc_cli_test(simulate_help_numbering ok "simulate;--help" "p0,...,p\\{N-1\\}"
  "chambers numbered from 0")

foreach(case overrides_in_meta plant_override run_resume config_fallback version_revision
        identify_checks_inputs report_honest list_descriptions_whole
        animate_leaves_no_scratch suite_interrupt)
  add_test(NAME app.${case}
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli_cases.py ${case}
            $<TARGET_FILE:softmpc> ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
  set_tests_properties(app.${case} PROPERTIES TIMEOUT 300
    ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;SOFTMPC_DATA_DIR=")
endforeach()
# The first day's usage errors on the running commands (as above: exit 2, softmpc: error:).
softmpc_cli_exit(usage_jobs_zero 2
  "suite;${PROJECT_SOURCE_DIR}/config/suites/demo_seeds.yaml;--out;${never};--jobs;0"
  "^softmpc: error: --jobs: must be an integer >= 1, got '0'\n"
  "softmpc: see 'softmpc suite --help'" REJECT "not in range" "1797693134862315")
softmpc_cli_exit(usage_jobs_not_a_number 2 "paper;--out;${never};--jobs;two"
  "^softmpc: error: --jobs: must be an integer >= 1, got 'two'")
softmpc_cli_exit(usage_seed_negative 2 "run;${circle};--out;${never};--seed;-1"
  "^softmpc: error: --seed: must be an integer >= 0, got '-1'")
softmpc_cli_exit(usage_seed_not_unsigned 2 "excite;--out;${never}.csv;--seed;-1"
  "^softmpc: error: --seed: expected a non-negative integer, got '-1'" REJECT "Could not convert")
softmpc_cli_exit(usage_run_no_scenario 2 "run;--out;${never}"
  "^softmpc: error: scenario is required" "softmpc: see 'softmpc run --help'")
softmpc_cli_exit(usage_shard_beyond 2
  "suite;${PROJECT_SOURCE_DIR}/config/suites/demo_seeds.yaml;--out;${never};--shard;9/8"
  "^softmpc: error: --shard '9/8': need 1 <= k <= n")
softmpc_cli_exit(config_error_prefix 2 "run;${circle};--out;${never};--set;reference.perod_s=5"
  "^softmpc: error: --set reference.perod_s=5 \\(on [^\n]*circle.yaml\\): 'reference.perod_s': unknown key")
softmpc_cli_exit(help_suite_defaults 0 "suite;--help"
  "-j,--jobs INT >= 1 +Runs in parallel on this machine \\(default: 1\\)"
  "--shard TEXT +Run only shard k of n [^\n]*\\(default: 1/1\\)"
  "--duration FLOAT +Run length in seconds \\(default: the scenario's duration_s\\)"
  "--resume +Continue an interrupted suite, skipping finished runs \\(not with --force\\)")

softmpc_cli_test(paper_help_lists_every_figure ok "paper;--help" "circle, square, obstacle, two_obstacles, narrow_hole, robustness, faults")

# softmpc replay-controller: the lab's controller replayed on the held-out logs' states; a
# scenario without a recorded reference, or a controller the suite does not have, is refused.
softmpc_cli_test(replay_controller_lab ok
  "replay-controller;${PROJECT_SOURCE_DIR}/config/suites/paper_sim_to_real.yaml;--controller;lab_mpc"
  "\\| replay_mpc_hor73 \\| lab_mpc \\| 330 \\|;\\| replay_mpc_longtime2 \\| lab_mpc \\| 516 \\|;segments alike: logged")
# The lab replica drives its segments alike on the held-out logs, as the lab's controller did.
add_test(NAME app.replay_controller_lab_replica
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/lab_replica_test.py $<TARGET_FILE:softmpc>
          ${PROJECT_SOURCE_DIR}/config/suites/paper_sim_to_real.yaml)
softmpc_cli_test(replay_controller_not_recorded fail
  "replay-controller;${PROJECT_SOURCE_DIR}/config/scenarios/circle.yaml"
  "circle.yaml.*reference.*needs a recorded reference")
softmpc_cli_test(replay_controller_unknown_controller fail
  "replay-controller;${PROJECT_SOURCE_DIR}/config/suites/paper_sim_to_real.yaml;--controller;nope"
  "no run has a controller named nope")

# softmpc paper / report on figure directories: shortened runs said so, claims kept by report,
# figures run alone leave the others in paper.md.
if(TARGET softmpc_reports)
  add_test(NAME app.paper_workflow
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/paper_workflow_test.py $<TARGET_FILE:softmpc>)
  set_tests_properties(app.paper_workflow PROPERTIES TIMEOUT 300 PROCESSORS 2)
endif()
