# integration tests (CLI): drive the gyrocal binary as a subprocess and check its exit
# status, stdout and stderr. Fixtures are written with gyrocal::io; --json output is
# parsed with nlohmann_json.
gyrocal_add_test(NAME cli_test
  SOURCES run_process.cc
          cli_bad_input_test.cc cli_bad_args_test.cc cli_parity_test.cc cli_json_test.cc
          cli_table_test.cc cli_synth_test.cc run_process_test.cc
          cli_sine_test.cc cli_shock_test.cc cli_multiposition_test.cc
  LIBS gyrocal::io nlohmann_json::nlohmann_json)
if(TARGET cli_test)
  target_include_directories(cli_test PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(cli_test PRIVATE GYROCAL_BINARY="$<TARGET_FILE:gyrocal>")
  add_dependencies(cli_test gyrocal)
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/recovery.cmake)
