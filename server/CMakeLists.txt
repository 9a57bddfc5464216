# gyrocal::server — the service's core: the job-type registry (job_types.h), procedures (one
# per job type), job admission, verdicts and the job engine. It reads the API's params
# messages (gyrocal::api_proto) but includes no gRPC header: the gRPC adapter is in grpc/,
# the server config in gyrocal::serve_config (docs/architecture.md).
add_library(gyrocal_server STATIC job_types.cc job_limits.cc procedure.cc rate_procedure.cc
            allan_procedure.cc multiposition_procedure.cc frequency_response_procedure.cc
            shock_procedure.cc)
add_library(gyrocal::server ALIAS gyrocal_server)
# What every API adapter shares: admission checks, verdicts, queued jobs' waiting reasons,
# spec limits checked against the registry's metrics, a DUT's channel noise.
target_sources(gyrocal_server PRIVATE job_admission.cc verdicts.cc waiting_reasons.cc
                                     spec_limits.cc noise_models.cc)
# The job engine (job_engine.h) and its step data blobs (step_codec.h).
target_sources(gyrocal_server PRIVATE step_codec.cc job_engine.cc job_run.cc)
target_include_directories(gyrocal_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gyrocal_server PUBLIC gyrocal::hardware gyrocal::storage gyrocal::api_proto
                      nlohmann_json::nlohmann_json
                      PRIVATE gyrocal::analysis gyrocal::analysis_json fmt::fmt)
target_compile_definitions(gyrocal_server PRIVATE GYROCAL_SERVER_VERSION="${PROJECT_VERSION}")

# gyrocal::serve_config — the config of `gyrocal serve` (docs/server.md) and the startup of
# its stations (store rows, certificates, Modbus tables and DDS acquisitions).
add_library(gyrocal_serve_config STATIC serve_config.cc serve_stations.cc)
add_library(gyrocal::serve_config ALIAS gyrocal_serve_config)
target_link_libraries(gyrocal_serve_config PUBLIC gyrocal::server gyrocal::storage
                      PRIVATE gyrocal::io_toml gyrocal::hardware fmt::fmt spdlog::spdlog
                              nlohmann_json::nlohmann_json)

# Procedures against the simulated lab over loopback Modbus and DDS.
gyrocal_add_test(NAME server_procedure_test SOURCES procedure_test.cc procedures_dynamic_test.cc
                 LIBS gyrocal::server gyrocal::sim_lab gyrocal::hardware_testing gyrocal::analysis
                      gyrocal::validation)

# The job engine against a real SQLite store and a simulated station.
gyrocal_add_test(NAME server_job_engine_test SOURCES job_engine_test.cc step_codec_test.cc
                 LIBS gyrocal::server gyrocal::storage gyrocal::sim_lab gyrocal::hardware_testing
                      gyrocal::test_support gyrocal::validation)

# The registry, job admission and verdicts (no station needed), and the server config.
gyrocal_add_test(NAME server_core_test SOURCES job_types_test.cc verdicts_test.cc spec_limits_test.cc
                 serve_config_test.cc noise_models_test.cc
                 LIBS gyrocal::server gyrocal::serve_config gyrocal::storage
                      gyrocal::hardware_testing)
# The tests share server/test_rig.h (simulated stations for the server tests).
if(GYROCAL_BUILD_TESTS)
  target_include_directories(server_procedure_test PRIVATE ${PROJECT_SOURCE_DIR})
  target_include_directories(server_job_engine_test PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(server_core_test PRIVATE
                             GYROCAL_DOCS_DIR="${PROJECT_SOURCE_DIR}/docs")
endif()

# The gRPC API adapter (docs/api.md).
add_subdirectory(grpc)
