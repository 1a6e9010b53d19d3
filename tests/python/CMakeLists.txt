# The Python module's tests (pytest), against the module in the build tree (no install needed):
# one CTest test per file, so `ctest -R python -j 2` runs them side by side.
file(GLOB python_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.py)
foreach(file ${python_tests})
  get_filename_component(name ${file} NAME_WE)
  string(REGEX REPLACE "^test_" "" name ${name})
  add_test(NAME python.${name}
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${file}
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(python.${name} PROPERTIES TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;SOFTMPC_BIN=$<TARGET_FILE:softmpc>;PYTHONDONTWRITEBYTECODE=1;SOFTMPC_BUILD_DIR=${PROJECT_BINARY_DIR};SOFTMPC_PYTHON_INSTALL_DIR=${SOFTMPC_PYTHON_INSTALL_DIR}")
endforeach()
