# integration tests (CLI): drive the gyrocal binary as a subprocess and check its exit
# status, stdout and stderr. Fixtures are written with gyrocal::io; --json output is
# parsed with nlohmann_json.
gyrocal_add_test(NAME cli_test
  SOURCES run_process.cc
          cli_bad_input_test.cc cli_bad_args_test.cc cli_parity_test.cc cli_json_test.cc
          cli_table_test.cc cli_synth_test.cc run_process_test.cc
          cli_sine_test.cc cli_shock_test.cc cli_multiposition_test.cc cli_sim_test.cc
          cli_verify_test.cc
  LIBS gyrocal::io gyrocal::storage gyrocal::server gyrocal::test_support
       gyrocal::analysis_testing gyrocal::sim_lab gyrocal::hardware_testing
       nlohmann_json::nlohmann_json)
if(TARGET cli_test)
  target_include_directories(cli_test PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(cli_test PRIVATE GYROCAL_BINARY="$<TARGET_FILE:gyrocal>")
  add_dependencies(cli_test gyrocal)
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/recovery.cmake)

# The Modbus register map driven by an independent (pymodbus) client.
gyrocal_add_test(NAME modbus_third_party_test SOURCES modbus_third_party_test.cc run_process.cc
  LIBS gyrocal::sim_lab gyrocal::hardware_testing)
if(TARGET modbus_third_party_test)
  target_include_directories(modbus_third_party_test PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(modbus_third_party_test PRIVATE
    GYROCAL_THIRD_PARTY_CLIENT="${CMAKE_CURRENT_SOURCE_DIR}/modbus/third_party_client.py")
endif()

# The simulated lab end to end against the analysis library (Modbus + DDS on loopback).
gyrocal_add_test(NAME sim_lab_integration_test SOURCES sim_lab_integration_test.cc
  LIBS gyrocal::sim_lab gyrocal::hardware gyrocal::hardware_testing gyrocal::analysis)

# deploy/demo/compare_truth.py against the truth files of the demo's lab: every metric it
# prints has an E or says why not, each against its station's truth; its shock truth is
# what the shock estimator measures on noiseless records (docs/simulator.md "DUT dynamics").
add_test(NAME demo_compare_truth
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/demo/compare_truth_test.py
                 $<TARGET_FILE:gyrocal> ${PROJECT_SOURCE_DIR})
set_tests_properties(demo_compare_truth PROPERTIES TIMEOUT 300 ENVIRONMENT "${GYROCAL_TEST_ENV}")

# The .proto files as a third-party contract: Python stubs from Debian's protoc + grpcio.
add_test(NAME api_python_stubs
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/api/python_stubs.sh ${PROJECT_SOURCE_DIR}/api)

# gyrocal serve driven by an independent Python client (stubs from Debian's protoc).
add_test(NAME api_python_client
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/api/python_client_test.py
                 $<TARGET_FILE:gyrocal> ${PROJECT_SOURCE_DIR}/api)
set_tests_properties(api_python_client PROPERTIES TIMEOUT 60)

# The client verbs of the gyrocal binary against gyrocal sim + gyrocal serve (docs/cli.md).
add_test(NAME api_cli_client
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/api/cli_client_test.py
                 $<TARGET_FILE:gyrocal>)
set_tests_properties(api_cli_client PROPERTIES TIMEOUT 90 ENVIRONMENT "${GYROCAL_TEST_ENV}")

# gyrocal serve with a TLS certificate and key in its config; the CLI with --ca-cert.
add_test(NAME api_tls
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/api/tls_test.py $<TARGET_FILE:gyrocal>)
set_tests_properties(api_tls PROPERTIES TIMEOUT 60 ENVIRONMENT "${GYROCAL_TEST_ENV}")

# A station whose table is down when gyrocal serve starts joins once it answers.
add_test(NAME api_late_station
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/api/late_station_test.py
                 $<TARGET_FILE:gyrocal>)
set_tests_properties(api_late_station PROPERTIES TIMEOUT 90 ENVIRONMENT "${GYROCAL_TEST_ENV}")

# The server's Allan result equals `gyrocal analyze allan` of the blob it stored (streamed to
# the store as recorded, analysed from the mapped file).
add_test(NAME api_allan_blob
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/api/allan_blob_test.py
                 $<TARGET_FILE:gyrocal>)
set_tests_properties(api_allan_blob PROPERTIES TIMEOUT 180 ENVIRONMENT "${GYROCAL_TEST_ENV}")

# Every end of every job type leaves its table at rest (mode register read over Modbus).
add_test(NAME api_table_at_rest
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/api/table_at_rest_test.py
                 $<TARGET_FILE:gyrocal> ${PROJECT_SOURCE_DIR}/api)
set_tests_properties(api_table_at_rest PROPERTIES TIMEOUT 240 ENVIRONMENT "${GYROCAL_TEST_ENV}")

# The crash campaign, short: a five-job plan, gyrocal serve killed at each failpoint and at
# 5 random instants (docs/reliability.md; bench/crash_campaign.sh runs the long one).
add_test(NAME api_crash_campaign
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/api/crash_campaign.py
                 $<TARGET_FILE:gyrocal> ${PROJECT_SOURCE_DIR}/api --kills 5 --seed 1)
set_tests_properties(api_crash_campaign PROPERTIES TIMEOUT 300 ENVIRONMENT "${GYROCAL_TEST_ENV}")

# The fault campaign, short: every simulator fault injected into every job type while it
# steps, one round each (docs/reliability.md; bench/fault_campaign.sh runs the long one).
add_test(NAME api_fault_campaign
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/api/fault_campaign.py
                 $<TARGET_FILE:gyrocal> ${PROJECT_SOURCE_DIR}/api --reps 1 --seed 1)
set_tests_properties(api_fault_campaign PROPERTIES TIMEOUT 400 ENVIRONMENT "${GYROCAL_TEST_ENV}")

# One gyrocal serve per data directory; a restart applies station changes of the config.
add_test(NAME api_serve_restart
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/api/serve_restart_test.py
                 $<TARGET_FILE:gyrocal>)
set_tests_properties(api_serve_restart PROPERTIES TIMEOUT 60 ENVIRONMENT "${GYROCAL_TEST_ENV}")

# gyrocal serve claims jobs only once its API serves: a server that cannot bind claims none.
add_test(NAME api_serve_startup
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/api/serve_startup_test.py
                 $<TARGET_FILE:gyrocal>)
set_tests_properties(api_serve_startup PROPERTIES TIMEOUT 90 ENVIRONMENT "${GYROCAL_TEST_ENV}")

# Every shell block of README.md and docs/*.md, run as pasted (docs/testing.md "The docs'
# commands"), with this build as build/: gyrocal sim + gyrocal serve where a block needs them.
add_test(NAME docs_commands
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/docs/doc_commands_test.py
                 ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(docs_commands PROPERTIES TIMEOUT 240 ENVIRONMENT "${GYROCAL_TEST_ENV}")

# docs/architecture.md's layer tables against the library graph CMake builds (the targets
# file is written by the top-level CMakeLists.txt at configure time).
add_test(NAME docs_architecture
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/docs/architecture_test.py
                 ${PROJECT_SOURCE_DIR}/docs/architecture.md ${PROJECT_BINARY_DIR}/gyrocal_targets.txt)

# Service-level crash and fault tests: gyrocal sim + gyrocal serve as child processes (kill -9
# mid-job and restart; faults injected through the simulator's admin registers), real SQLite
# in temp dirs, gRPC and Modbus on 127.0.0.1, DDS pinned to loopback. Label "service".
if(GYROCAL_BUILD_TESTS)
  find_package(gRPC CONFIG REQUIRED)
  add_executable(service_test service_crash_test.cc service_fault_test.cc service_harness.cc
                 background_process.cc background_process_test.cc run_process.cc)
  target_link_libraries(service_test PRIVATE gyrocal::api_grpc gyrocal::hardware gyrocal::storage
                        PkgConfig::MODBUS fmt::fmt nlohmann_json::nlohmann_json
                        GTest::gtest GTest::gtest_main)
  target_include_directories(service_test PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(service_test PRIVATE GYROCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             GYROCAL_BINARY="$<TARGET_FILE:gyrocal>")
  add_dependencies(service_test gyrocal)
  gtest_discover_tests(service_test PROPERTIES ENVIRONMENT "${GYROCAL_TEST_ENV}" LABELS service
                       TIMEOUT 120 DISCOVERY_TIMEOUT 60)
endif()

# One owner per table: a second server with the same station waits for the first one's lease.
add_test(NAME api_two_servers
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/api/two_servers_test.py
                 $<TARGET_FILE:gyrocal>)
set_tests_properties(api_two_servers PROPERTIES TIMEOUT 240 ENVIRONMENT "${GYROCAL_TEST_ENV}")
