find_package(GTest REQUIRED)
include(GoogleTest)
# Tests find shipped files (config/, data/) through this directory.
set(SOFTMPC_TEST_DEFS SOFTMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SOFTMPC_BINARY_DIR="${PROJECT_BINARY_DIR}")

# softmpc_test(name SOURCES ... LIBS ...): one GoogleTest binary, its tests registered in CTest.
function(softmpc_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_definitions(${name} PRIVATE ${SOFTMPC_TEST_DEFS})
  target_compile_options(${name} PRIVATE -Wall -Wextra)
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

set(test_dirs common model ${SOFTMPC_COMPONENTS} app install docs cluster)
if(TARGET softmpc_realtime)
  list(APPEND test_dirs realtime)
endif()
if(SOFTMPC_HAVE_PYTHON)
  list(APPEND test_dirs python)
endif()
foreach(dir ${test_dirs})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
