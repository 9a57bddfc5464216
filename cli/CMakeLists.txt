# The gyrocal executable: subcommand dispatch (CLI11 only in main.cc) and the offline
# commands. Library code stays in the libraries; this folder is the thin client.
configure_file(version.h.in ${CMAKE_CURRENT_BINARY_DIR}/cli/version.h @ONLY)

add_library(gyrocal_cli STATIC analyze_allan.cc analyze_rate.cc analyze_sine.cc analyze_response.cc
            analyze_shock.cc analyze_multiposition.cc synth.cc sim.cc record.cc verify.cc errors.cc
            json_output.cc logging.cc serve.cc validate.cc
            client_common.cc client_catalog.cc client_jobs.cc client_watch.cc client_results.cc)
target_include_directories(gyrocal_cli PUBLIC ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(gyrocal_cli PUBLIC gyrocal::common
                      PRIVATE gyrocal::analysis gyrocal::analysis_json gyrocal::io
                              gyrocal::sim_models gyrocal::sim_lab gyrocal::hardware gyrocal::storage
                              gyrocal::server gyrocal::server_grpc gyrocal::serve_config gyrocal::api_grpc
                              gyrocal::validation
                              spdlog::spdlog fmt::fmt
                              nlohmann_json::nlohmann_json)

add_executable(gyrocal main.cc)
target_link_libraries(gyrocal PRIVATE gyrocal_cli CLI11::CLI11)
