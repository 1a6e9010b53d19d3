# The installed package works for an outside project: install to a scratch prefix, build a
# consumer with find_package(softmpc), run it on the installed SoPrA config.
add_test(NAME install.find_package_consumer
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_work
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)
set_tests_properties(install.find_package_consumer PROPERTIES TIMEOUT 600)
