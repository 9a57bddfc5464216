# gyrocal::hardware_testing — test-only, header-only: the turntable capabilities the tests
# and benchmarks build their tables from (gyrocal/hardware/testing/turntables.h). No GTest:
# the benchmarks use it too.
add_library(gyrocal_hardware_testing INTERFACE)
add_library(gyrocal::hardware_testing ALIAS gyrocal_hardware_testing)
target_include_directories(gyrocal_hardware_testing INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gyrocal_hardware_testing INTERFACE gyrocal::hardware)
