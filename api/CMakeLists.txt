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
