# gyrocal::sim_models — pure, seeded sensor and noise models of the simulated lab (no I/O).
# The simulated lab (gyrocal::sim_lab below) and `gyrocal synth` build on these.
add_library(gyrocal_sim_models STATIC
  random.cc noise.cc flicker_noise.cc bias_instability.cc rate_sensor.cc gyro_model.cc
  presets.cc imu_model.cc)
add_library(gyrocal::sim_models ALIAS gyrocal_sim_models)
target_include_directories(gyrocal_sim_models PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gyrocal_sim_models PUBLIC gyrocal::common PRIVATE Eigen3::Eigen)
# Seeded sequences must not depend on the target CPU: without this, GCC contracts a*b + c
# into an FMA wherever the target has one (its default in GNU mode), which rounds
# differently from the separate multiply and add, so x86-64 and AArch64 builds would
# produce different records for the same seed. (Eigen's FFT in flicker_noise.cc still gets
# FMA instructions on such targets; flicker_noise.h states the consequence.)
target_compile_options(gyrocal_sim_models PRIVATE -ffp-contract=off)

gyrocal_add_test(NAME sim_models_test
  SOURCES random_test.cc noise_test.cc flicker_noise_test.cc bias_instability_test.cc
          gyro_model_test.cc presets_test.cc
  LIBS gyrocal::sim_models Eigen3::Eigen)
# IMU triad model of the multi-position calibration (docs/methods.md §9).
gyrocal_add_test(NAME sim_imu_model_test SOURCES imu_model_test.cc
                 LIBS gyrocal::sim_models Eigen3::Eigen)

# The simulated turntable controller (servo physics + register map behaviour).
add_library(gyrocal_sim_lab STATIC table_controller.cc table_registers.cc table_station.cc
            kinematics.cc dut.cc sim_station.cc lab_config.cc)
add_library(gyrocal::sim_lab ALIAS gyrocal_sim_lab)
target_link_libraries(gyrocal_sim_lab PUBLIC gyrocal::hardware gyrocal::sim_models
                      nlohmann_json::nlohmann_json Threads::Threads
                      PRIVATE gyrocal_analysis_base fmt::fmt PkgConfig::MODBUS
                              gyrocal::io_toml)
gyrocal_add_test(NAME sim_lab_test SOURCES table_controller_test.cc kinematics_test.cc dut_test.cc
                 LIBS gyrocal::sim_lab gyrocal::hardware_testing)
# Our Modbus client against the simulated station over real loopback TCP.
gyrocal_add_test(NAME modbus_loopback_test SOURCES modbus_loopback_test.cc
                 LIBS gyrocal::sim_lab gyrocal::hardware gyrocal::hardware_testing
                      PkgConfig::MODBUS)
# A whole station: Modbus in, DDS out, on loopback.
gyrocal_add_test(NAME sim_station_test SOURCES sim_station_test.cc lab_config_test.cc window_test.cc
                 LIBS gyrocal::sim_lab gyrocal::hardware_testing PkgConfig::MODBUS)
