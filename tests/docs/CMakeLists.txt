# The documentation's shell commands, run as written (doc_commands.py: what it reads, where it
# runs them, the --duration it appends to softmpc run/suite/paper, and the skip marker), and the
# runner's own behaviour on fixture pages. Debian's interpreter: a python3 on PATH may be a shim.
if(EXISTS /usr/bin/python3)
  set(docs_python /usr/bin/python3)
elseif(Python3_EXECUTABLE)
  set(docs_python ${Python3_EXECUTABLE})
else()
  message(STATUS "softmpc: docs tests not registered (no /usr/bin/python3)")
  return()
endif()

add_test(NAME docs.runner
  COMMAND ${docs_python} ${CMAKE_CURRENT_SOURCE_DIR}/runner_test.py ${PROJECT_SOURCE_DIR}
          ${PROJECT_BINARY_DIR})
set_tests_properties(docs.runner PROPERTIES TIMEOUT 300 ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")

# Every document a file points to is in the repository (no development documents outside it,
# no broken markdown link or page path).
add_test(NAME docs.references
  COMMAND ${docs_python} ${CMAKE_CURRENT_SOURCE_DIR}/doc_references.py ${PROJECT_SOURCE_DIR})
set_tests_properties(docs.references PROPERTIES TIMEOUT 120 ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")

# The pages name the Python module and gnuplot's plots: only a full build runs them all.
if(SOFTMPC_HAVE_PYTHON AND TARGET softmpc_reports AND TARGET softmpc_identification)
  add_test(NAME docs.commands
    COMMAND ${docs_python} ${CMAKE_CURRENT_SOURCE_DIR}/doc_commands.py
            --source ${PROJECT_SOURCE_DIR} --build ${PROJECT_BINARY_DIR})
  set_tests_properties(docs.commands PROPERTIES TIMEOUT 900 PROCESSORS 2
    ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
else()
  message(STATUS "softmpc: docs.commands not registered (needs every component and the Python module)")
endif()

# The README's numbers of the main job and the pages' tables marked as coming from the figures
# circle and square (scripts/doc_tables.py) against a fresh full-length run of both (about
# 2 minutes).
if(TARGET softmpc_reports)
  add_test(NAME docs.figure_numbers
    COMMAND ${docs_python} ${CMAKE_CURRENT_SOURCE_DIR}/figure_numbers.py
            --softmpc $<TARGET_FILE:softmpc> --source ${PROJECT_SOURCE_DIR})
  set_tests_properties(docs.figure_numbers PROPERTIES TIMEOUT 900 PROCESSORS 2
    ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
endif()

# Every marked table against its figure's record in docs/data (the figures too long to rerun
# here: robustness, sim_to_real; and the cheap ones, rerun above), and the tool itself on the
# fixture checkout tests/docs/fixtures/tables.
add_test(NAME docs.recorded_tables
  COMMAND ${docs_python} ${PROJECT_SOURCE_DIR}/scripts/doc_tables.py check --recorded
          --source ${PROJECT_SOURCE_DIR})
add_test(NAME docs.tables_tool
  COMMAND ${docs_python} ${CMAKE_CURRENT_SOURCE_DIR}/tables_test.py ${PROJECT_SOURCE_DIR})
set_tests_properties(docs.recorded_tables docs.tables_tool PROPERTIES TIMEOUT 120
  ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
