# api/: the public wire contracts. dds/: the sample-block IDL (docs/dds.md), compiled by
# Cyclone DDS's idlc into C (hence C is enabled at the top level).
find_package(CycloneDDS 0.10 REQUIRED CONFIG)
idlc_generate(TARGET gyrocal_samples_idl FILES ${CMAKE_CURRENT_SOURCE_DIR}/dds/gyrocal_samples.idl
              WARNINGS no-implicit-extensibility)
# idlc_generate gives an INTERFACE library whose .c is compiled into every user; wrap it once.
add_library(gyrocal_api_dds STATIC dds_types.c)
add_library(gyrocal::api_dds ALIAS gyrocal_api_dds)
# PRIVATE: the generated .c is compiled here once; users get the header directory.
target_link_libraries(gyrocal_api_dds PRIVATE gyrocal_samples_idl PUBLIC CycloneDDS::ddsc)
target_include_directories(gyrocal_api_dds PUBLIC ${CMAKE_CURRENT_BINARY_DIR})

# gyrocal/v1/*.proto: the gRPC API (docs/api.md), package gyrocal.v1. Generated C++ goes to
# the build tree. Two targets, so that code which needs the messages (the job-type registry
# of gyrocal::server reads the params messages) does not depend on gRPC:
#   gyrocal::api_proto — the messages only: #include "gyrocal/v1/jobs.pb.h" (libprotobuf);
#   gyrocal::api_grpc  — the service stubs: #include "gyrocal/v1/jobs.grpc.pb.h" (gRPC).
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
set(GYROCAL_PROTOS
    ${CMAKE_CURRENT_SOURCE_DIR}/gyrocal/v1/common.proto
    ${CMAKE_CURRENT_SOURCE_DIR}/gyrocal/v1/catalog.proto
    ${CMAKE_CURRENT_SOURCE_DIR}/gyrocal/v1/jobs.proto
    ${CMAKE_CURRENT_SOURCE_DIR}/gyrocal/v1/results.proto)
add_library(gyrocal_api_proto STATIC ${GYROCAL_PROTOS})
add_library(gyrocal::api_proto ALIAS gyrocal_api_proto)
target_include_directories(gyrocal_api_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(gyrocal_api_proto PUBLIC protobuf::libprotobuf)
# Generated code is not ours to keep warning-free.
target_compile_options(gyrocal_api_proto PRIVATE -w)
protobuf_generate(TARGET gyrocal_api_proto LANGUAGE cpp IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})

add_library(gyrocal_api_grpc STATIC)
add_library(gyrocal::api_grpc ALIAS gyrocal_api_grpc)
target_link_libraries(gyrocal_api_grpc PUBLIC gyrocal::api_proto gRPC::grpc++)
target_compile_options(gyrocal_api_grpc PRIVATE -w)
protobuf_generate(TARGET gyrocal_api_grpc LANGUAGE grpc GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
                  PROTOS ${GYROCAL_PROTOS}
                  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR} PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
