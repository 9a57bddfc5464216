# gyrocal::server_grpc — the gRPC API adapter (docs/api.md): thin services that translate
# proto <-> core types and call the core. Generated gRPC headers are included only by these
# .cc files.
find_package(gRPC CONFIG REQUIRED)
add_library(gyrocal_server_grpc STATIC adapter.cc catalog_service.cc job_service.cc
            result_service.cc grpc_server.cc)
add_library(gyrocal::server_grpc ALIAS gyrocal_server_grpc)
target_include_directories(gyrocal_server_grpc PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gyrocal_server_grpc PUBLIC gyrocal::server gyrocal::storage
                      PRIVATE gyrocal::api_grpc gRPC::grpc++_reflection fmt::fmt spdlog::spdlog
                              nlohmann_json::nlohmann_json)
# Reflection registers itself from a static initialiser: keep the library linked.
target_link_options(gyrocal_server_grpc INTERFACE "LINKER:--no-as-needed")

gyrocal_add_test(NAME server_grpc_test SOURCES grpc_server_test.cc
                 LIBS gyrocal::server_grpc gyrocal::serve_config gyrocal::api_grpc gyrocal::sim_lab
                      gyrocal::storage gyrocal::hardware_testing gyrocal::test_support
                      gyrocal::validation gyrocal::analysis)
if(GYROCAL_BUILD_TESTS)
  target_include_directories(server_grpc_test PRIVATE ${PROJECT_SOURCE_DIR})  # server/test_rig.h
endif()
