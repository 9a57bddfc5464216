# hardware/: the Turntable interface and its register map (ModbusTurntable and the
# acquisition transports come with issue 4), and sim/, the simulated lab's models.
add_library(gyrocal_hardware STATIC turntable.cc modbus_registers.cc modbus_turntable.cc)
add_library(gyrocal::hardware ALIAS gyrocal_hardware)
target_include_directories(gyrocal_hardware PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gyrocal_hardware PUBLIC gyrocal::common PRIVATE fmt::fmt PkgConfig::MODBUS
                      Threads::Threads)

gyrocal_add_test(NAME hardware_test SOURCES turntable_test.cc modbus_registers_test.cc
                 LIBS gyrocal::hardware)

add_subdirectory(sim)
