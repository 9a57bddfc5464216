# gyrocal::server — the service's core: procedures (one per job type); the job engine and
# the gRPC adapter follow (issue 5).
add_library(gyrocal_server STATIC procedure.cc rate_procedure.cc allan_procedure.cc
            multiposition_procedure.cc frequency_response_procedure.cc shock_procedure.cc)
add_library(gyrocal::server ALIAS gyrocal_server)
target_include_directories(gyrocal_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gyrocal_server PUBLIC gyrocal::hardware nlohmann_json::nlohmann_json
                      PRIVATE gyrocal::analysis gyrocal::analysis_json fmt::fmt)

# Procedures against the simulated lab over loopback Modbus and DDS.
gyrocal_add_test(NAME server_procedure_test SOURCES procedure_test.cc procedures_dynamic_test.cc
                 LIBS gyrocal::server gyrocal::sim_lab gyrocal::analysis)
