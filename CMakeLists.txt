cmake_minimum_required(VERSION 3.25)
# C is enabled because the Cyclone DDS IDL compiler emits C sources (hardware layer).
project(gyrocal VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
# GNU extensions stay on (-std=gnu++20): vector extensions in the Allan kernel, and
# -ffp-contract=fast so a*b+c becomes an FMA where the target has one.
set(CMAKE_CXX_EXTENSIONS ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(GYROCAL_BUILD_TESTS "Build the test suite" ON)
option(GYROCAL_BUILD_BENCHMARKS "Build the Google Benchmark targets" ON)

# ccache, when installed, makes rebuilds in fresh clones and extra build directories cheap;
# paths are rewritten relative to the source tree so every clone shares one cache.
find_program(GYROCAL_CCACHE ccache)
if(GYROCAL_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_C_COMPILER_LAUNCHER env CCACHE_BASEDIR=${CMAKE_SOURCE_DIR} CCACHE_NOHASHDIR=1 ${GYROCAL_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER env CCACHE_BASEDIR=${CMAKE_SOURCE_DIR} CCACHE_NOHASHDIR=1 ${GYROCAL_CCACHE})
endif()

add_compile_options(-Wall -Wextra -Wpedantic -Wno-psabi)
# -Wpedantic flags GNU vector extensions only when used through the [] subscript on
# older compilers; the kernel uses documented builtins only.

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED CONFIG)
find_package(Ceres 2.1 REQUIRED CONFIG)
find_package(Boost 1.74 REQUIRED)          # header-only: Boost.Math (chi-square quantiles)
find_package(fmt 9 REQUIRED CONFIG)
find_package(spdlog 1.10 REQUIRED CONFIG)
find_package(CLI11 2.1 REQUIRED CONFIG)
find_package(nlohmann_json 3.11 REQUIRED CONFIG)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET libmodbus>=3.1.6)  # no CMake config shipped
find_package(tomlplusplus 3 REQUIRED CONFIG)

if(GYROCAL_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED CONFIG)
  include(GoogleTest)
  # Every test runs with DDS pinned to loopback (see docs/testing.md), even the ones that do
  # not use DDS yet, so that no test can ever send discovery traffic off the host.
  set(GYROCAL_TEST_ENV
      "CYCLONEDDS_URI=<General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex></Discovery>")
endif()

# gyrocal_add_test(NAME name SOURCES a.cc ... LIBS lib ...)
function(gyrocal_add_test)
  cmake_parse_arguments(T "" "NAME" "SOURCES;LIBS" ${ARGN})
  if(NOT GYROCAL_BUILD_TESTS)
    return()
  endif()
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(${T_NAME} PRIVATE GYROCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${T_NAME} PROPERTIES ENVIRONMENT "${GYROCAL_TEST_ENV}"
                       DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(common)
add_subdirectory(io)
add_subdirectory(analysis)
add_subdirectory(api)
add_subdirectory(hardware)
add_subdirectory(server)
add_subdirectory(validation)
add_subdirectory(storage)
add_subdirectory(cli)
if(GYROCAL_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(GYROCAL_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

# The library graph as CMake sees it, one line per gyrocal library: name, type, its direct
# links, and the links it passes on to its users. tests/architecture_test.py checks the
# layer table of docs/architecture.md against it.
function(gyrocal_collect_targets dir out)
  get_property(here DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  get_property(subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(sub ${subdirs})
    gyrocal_collect_targets(${sub} below)
    list(APPEND here ${below})
  endforeach()
  set(${out} ${here} PARENT_SCOPE)
endfunction()
gyrocal_collect_targets(${PROJECT_SOURCE_DIR} gyrocal_all_targets)
set(gyrocal_graph "")
foreach(t ${gyrocal_all_targets})
  get_target_property(type ${t} TYPE)
  if(NOT t MATCHES "^gyrocal" OR NOT type MATCHES "LIBRARY$")
    continue()
  endif()
  set(links "")
  if(NOT type STREQUAL "INTERFACE_LIBRARY")
    get_target_property(links ${t} LINK_LIBRARIES)
  endif()
  get_target_property(iface ${t} INTERFACE_LINK_LIBRARIES)
  string(APPEND gyrocal_graph "${t}|${type}|${links}|${iface}\n")
endforeach()
file(WRITE ${PROJECT_BINARY_DIR}/gyrocal_targets.txt "${gyrocal_graph}")
