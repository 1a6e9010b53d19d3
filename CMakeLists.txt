cmake_minimum_required(VERSION 3.25)
project(softmpc VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# The build tree mirrors the install layout: bin/softmpc finds ../share/softmpc/config.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

option(SOFTMPC_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SOFTMPC_BUILD_BENCHMARKS "Build the Google Benchmark binaries" ON)
option(SOFTMPC_BUILD_PYTHON "Build the Python module softmpc (needs pybind11 and Python 3)" ON)
# The default build runs on any x86-64 (SSE2, Eigen's baseline). SOFTMPC_NATIVE compiles for this
# machine's instruction set (-march=native: AVX2 and FMA where it has them), faster small-matrix
# kernels in the QP, and binaries that may not run on an older CPU (docs/solver.md).
option(SOFTMPC_NATIVE "Compile for the build machine's CPU (-march=native)" OFF)
if(SOFTMPC_NATIVE)
  add_compile_options(-march=native)
  # Debian's KDL and Ceres are built for the baseline, where Eigen aligns its heap storage to
  # 16 bytes; with AVX Eigen would assume 32 and load a matrix KDL allocated with aligned AVX
  # loads (a crash in the first Dynamics()). 16 keeps our code's Eigen ABI theirs.
  add_compile_definitions(EIGEN_MAX_ALIGN_BYTES=16)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(orocos_kdl REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)

# Every library folder adds one target softmpc_<folder>, exported as softmpc::<folder>.
function(softmpc_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(softmpc_${name} ${ARG_SOURCES})
  add_library(softmpc::${name} ALIAS softmpc_${name})
  set_target_properties(softmpc_${name} PROPERTIES EXPORT_NAME ${name})
  target_include_directories(softmpc_${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/softmpc>)
  target_compile_options(softmpc_${name} PRIVATE -Wall -Wextra)
  target_link_libraries(softmpc_${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  install(TARGETS softmpc_${name} EXPORT softmpcTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  file(GLOB headers RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
  install(FILES ${headers} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/softmpc/${name})
endfunction()

# common/ (the configuration core) and model/ are always built. Libraries on top of the model; a subset can be built with -DSOFTMPC_COMPONENTS="plants;...".
set(SOFTMPC_COMPONENTS "plants;optimal_control;controllers;identification;experiments;reports" CACHE STRING
    "Library folders to build besides model/")
# controllers/ is built on optimal_control/: a list naming controllers without it (or a build
# tree configured before optimal_control/ existed) gets it, before controllers.
if("controllers" IN_LIST SOFTMPC_COMPONENTS AND NOT "optimal_control" IN_LIST SOFTMPC_COMPONENTS)
  list(FIND SOFTMPC_COMPONENTS controllers controllers_index)
  list(INSERT SOFTMPC_COMPONENTS ${controllers_index} optimal_control)
endif()
add_subdirectory(common)
add_subdirectory(model)
foreach(dir ${SOFTMPC_COMPONENTS})
  if(EXISTS ${PROJECT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
# The served loop (realtime/, docs/realtime.md) on top of the experiments, when ZeroMQ is there.
option(SOFTMPC_BUILD_REALTIME "Build realtime/ (softmpc serve, plant-server; needs libzmq, cppzmq)" ON)
if(SOFTMPC_BUILD_REALTIME AND TARGET softmpc_experiments AND TARGET softmpc_plants
   AND TARGET softmpc_controllers)
  add_subdirectory(realtime)
endif()
add_subdirectory(app)
add_custom_target(softmpc_resources ALL
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${PROJECT_SOURCE_DIR}/config
          ${PROJECT_BINARY_DIR}/share/softmpc/config
  COMMENT "Copying config/ into the build tree")
add_dependencies(softmpc softmpc_resources)

# The Python module (python/, docs/python.md): Debian's interpreter by default, since a python3
# on PATH (pyenv, a venv) may lack Debian's pybind11 and numpy.
set(SOFTMPC_HAVE_PYTHON OFF)
if(SOFTMPC_BUILD_PYTHON)
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python interpreter of the module")
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module)
  if(Python3_FOUND)
    find_package(pybind11 CONFIG)
  endif()
  set(python_libs plants controllers identification experiments reports)
  set(missing_libs)
  foreach(lib ${python_libs})
    if(NOT TARGET softmpc_${lib})
      list(APPEND missing_libs ${lib})
    endif()
  endforeach()
  if(NOT Python3_FOUND)
    message(STATUS "softmpc: Python module not built: no Python 3 interpreter with its headers "
                   "(install python3-dev, or set Python3_EXECUTABLE)")
  elseif(NOT pybind11_FOUND)
    message(STATUS "softmpc: Python module not built: pybind11 not found (install pybind11-dev)")
  elseif(missing_libs)
    message(STATUS "softmpc: Python module not built: needs the libraries ${missing_libs}")
  else()
    set(SOFTMPC_HAVE_PYTHON ON)
    add_subdirectory(python)
  endif()
endif()

if(SOFTMPC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SOFTMPC_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()

install(DIRECTORY config/ DESTINATION ${CMAKE_INSTALL_DATADIR}/softmpc/config)
install(EXPORT softmpcTargets NAMESPACE softmpc::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/softmpc)
configure_package_config_file(cmake/softmpcConfig.cmake.in
  ${PROJECT_BINARY_DIR}/softmpcConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/softmpc)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/softmpcConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/softmpcConfig.cmake
  ${PROJECT_BINARY_DIR}/softmpcConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/softmpc)
