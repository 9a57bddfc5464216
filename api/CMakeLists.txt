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
# the build tree: #include "gyrocal/v1/jobs.grpc.pb.h".
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
set(GYROCAL_PROTOS
    ${CMAKE_CURRENT_SOURCE_DIR}/gyrocal/v1/common.proto
    ${CMAKE_CURRENT_SOURCE_DIR}/gyrocal/v1/catalog.proto
    ${CMAKE_CURRENT_SOURCE_DIR}/gyrocal/v1/jobs.proto
    ${CMAKE_CURRENT_SOURCE_DIR}/gyrocal/v1/results.proto)
add_library(gyrocal_api_grpc STATIC ${GYROCAL_PROTOS})
add_library(gyrocal::api_grpc ALIAS gyrocal_api_grpc)
target_include_directories(gyrocal_api_grpc PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(gyrocal_api_grpc PUBLIC gRPC::grpc++ protobuf::libprotobuf)
# Generated code is not ours to keep warning-free.
target_compile_options(gyrocal_api_grpc PRIVATE -w)
protobuf_generate(TARGET gyrocal_api_grpc LANGUAGE cpp IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET gyrocal_api_grpc LANGUAGE grpc GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
                  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR} PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
