# gyrocal::server — the service's core: procedures (one per job type) and the job engine;
# the gRPC adapter is in grpc/ (issue 5).
add_library(gyrocal_server STATIC procedure.cc rate_procedure.cc allan_procedure.cc
            multiposition_procedure.cc frequency_response_procedure.cc shock_procedure.cc)
add_library(gyrocal::server ALIAS gyrocal_server)
# The job engine (job_engine.h) and its step data blobs (step_codec.h).
target_sources(gyrocal_server PRIVATE step_codec.cc job_engine.cc job_run.cc)
target_include_directories(gyrocal_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gyrocal_server PUBLIC gyrocal::hardware gyrocal::storage nlohmann_json::nlohmann_json
                      PRIVATE gyrocal::analysis gyrocal::analysis_json fmt::fmt)
target_compile_definitions(gyrocal_server PRIVATE GYROCAL_SERVER_VERSION="${PROJECT_VERSION}")

# Procedures against the simulated lab over loopback Modbus and DDS.
gyrocal_add_test(NAME server_procedure_test SOURCES procedure_test.cc procedures_dynamic_test.cc
                 LIBS gyrocal::server gyrocal::sim_lab gyrocal::hardware_testing gyrocal::analysis)

# The job engine against a real SQLite store and a simulated station.
gyrocal_add_test(NAME server_job_engine_test SOURCES job_engine_test.cc step_codec_test.cc
                 LIBS gyrocal::server gyrocal::storage gyrocal::sim_lab gyrocal::hardware_testing)
# The tests share server/test_rig.h (simulated stations for the server tests).
if(GYROCAL_BUILD_TESTS)
  target_include_directories(server_procedure_test PRIVATE ${PROJECT_SOURCE_DIR})
  target_include_directories(server_job_engine_test PRIVATE ${PROJECT_SOURCE_DIR})
endif()

# The gRPC API adapter and the server config (issue 5 §3–§4).
add_subdirectory(grpc)
