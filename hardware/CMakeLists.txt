# hardware/: turntables (interface, register map, Modbus TCP client) and acquisition
# (interface, DDS transport); sim/ is the simulated lab.
add_library(gyrocal_hardware STATIC turntable.cc modbus_registers.cc modbus_turntable.cc
            acquisition.cc dds_samples.cc file_replay.cc window.cc orientation.cc)
add_library(gyrocal::hardware ALIAS gyrocal_hardware)
target_include_directories(gyrocal_hardware PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gyrocal_hardware PUBLIC gyrocal::common PRIVATE fmt::fmt PkgConfig::MODBUS
                      gyrocal::api_dds gyrocal::io Threads::Threads)

gyrocal_add_test(NAME hardware_test SOURCES turntable_test.cc modbus_registers_test.cc
                 acquisition_test.cc file_replay_test.cc
                 LIBS gyrocal::hardware gyrocal::hardware_testing gyrocal::io)
# Real DDS on loopback (CYCLONEDDS_URI from gyrocal_add_test).
gyrocal_add_test(NAME dds_samples_test SOURCES dds_samples_test.cc LIBS gyrocal::hardware fmt::fmt)

add_subdirectory(testing)
add_subdirectory(sim)
