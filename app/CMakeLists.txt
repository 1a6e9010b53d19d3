# The commands (every *_command.cc registers itself) as an object library, so the executable
# and the Python module (python/) link the same commands; main.cc is the executable's alone.
# The model command always; the other commands need the full set of libraries.
set(cli_sources command_line.cc model_command.cc)
if(NOT "${SOFTMPC_COMPONENTS}" STREQUAL "")
  file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
  list(REMOVE_ITEM cli_sources ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
endif()
# serve and plant-server need realtime/ (built when ZeroMQ is there).
if(NOT TARGET softmpc_realtime)
  list(REMOVE_ITEM cli_sources ${CMAKE_CURRENT_SOURCE_DIR}/serve_command.cc
       ${CMAKE_CURRENT_SOURCE_DIR}/plant_server_command.cc)
endif()
add_library(softmpc_cli OBJECT ${cli_sources})
target_include_directories(softmpc_cli PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(softmpc_cli PRIVATE -Wall -Wextra)
target_link_libraries(softmpc_cli PUBLIC fmt::fmt nlohmann_json::nlohmann_json CLI11::CLI11)
# --version: the project's version, and the git revision when experiments/ records it.
target_compile_definitions(softmpc_cli PRIVATE SOFTMPC_VERSION="${PROJECT_VERSION}")
if(TARGET softmpc_git_revision)
  add_dependencies(softmpc_cli softmpc_git_revision)
  target_include_directories(softmpc_cli PRIVATE ${PROJECT_BINARY_DIR}/experiments/generated)
  target_compile_definitions(softmpc_cli PRIVATE SOFTMPC_HAVE_GIT_REVISION=1)
endif()
foreach(lib model plants controllers identification experiments realtime reports)
  if(TARGET softmpc_${lib})
    target_link_libraries(softmpc_cli PUBLIC softmpc::${lib})
  endif()
endforeach()

add_executable(softmpc main.cc)
target_compile_options(softmpc PRIVATE -Wall -Wextra)
target_link_libraries(softmpc PRIVATE softmpc_cli)
install(TARGETS softmpc RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
