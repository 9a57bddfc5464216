# gyrocal::analysis — pure numerics (vectors in, result structs out; no I/O, no threads of
# its own). Built as one static library per method so each compiles and tests alone;
# gyrocal::analysis links them all.

# earth.cc: Earth rate and WGS-84 gravity, shared with the simulated lab. uncertainty.cc takes
# the Student-t quantile of its coverage factors from Boost.Math.
add_library(gyrocal_analysis_base STATIC units.cc uncertainty.cc earth.cc)
target_include_directories(gyrocal_analysis_base PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gyrocal_analysis_base PUBLIC gyrocal::common fmt::fmt PRIVATE Boost::headers)

# Equivalent degrees of freedom, chi-square intervals, noise identification.
add_library(gyrocal_analysis_edf STATIC edf.cc)
target_link_libraries(gyrocal_analysis_edf PUBLIC gyrocal_analysis_base PRIVATE Boost::headers)

# IEEE 952 noise-term fit (Ceres).
add_library(gyrocal_analysis_noise_fit STATIC noise_fit.cc avar_covariance.cc)
target_link_libraries(gyrocal_analysis_noise_fit PUBLIC gyrocal_analysis_base
                      PRIVATE Ceres::ceres Eigen3::Eigen Boost::headers)

# Overlapping Allan / Hadamard / modified Allan deviation.
add_library(gyrocal_analysis_allan STATIC taus.cc phase.cc mirrored_buffer.cc allan_kernel.cc allan.cc)
target_link_libraries(gyrocal_analysis_allan
                      PUBLIC gyrocal_analysis_base gyrocal_analysis_edf gyrocal_analysis_noise_fit)

# Rate-table scale factor.
add_library(gyrocal_analysis_rate STATIC rate_scale_factor.cc)
target_link_libraries(gyrocal_analysis_rate PUBLIC gyrocal_analysis_base PRIVATE Eigen3::Eigen)

# Sine fits (3- and 4-parameter), per-frequency sensitivity/phase, response model fit.
add_library(gyrocal_analysis_sine STATIC sine_fit.cc sine_kernel.cc frequency_response.cc
            response_model.cc response_model_fit.cc)
target_link_libraries(gyrocal_analysis_sine PUBLIC gyrocal_analysis_base
                      PRIVATE Ceres::ceres Eigen3::Eigen)
gyrocal_add_test(NAME analysis_sine_test
                 SOURCES sine_fit_test.cc frequency_response_test.cc response_model_test.cc
                 LIBS gyrocal_analysis_sine)

# Quadrature decoding (Heydemann) and half-sine angular shock.
add_library(gyrocal_analysis_shock STATIC quadrature.cc differentiate.cc shock_fit.cc shock_detect.cc
            shock_summary.cc shock.cc)
target_link_libraries(gyrocal_analysis_shock PUBLIC gyrocal_analysis_base
                      PRIVATE Ceres::ceres Eigen3::Eigen)
gyrocal_add_test(NAME analysis_shock_test
                 SOURCES quadrature_test.cc differentiate_test.cc shock_test.cc
                 LIBS gyrocal_analysis_shock gyrocal::analysis_testing Eigen3::Eigen)

# 8/16-position calibration with Earth rate and gravity.
add_library(gyrocal_analysis_multiposition STATIC multiposition.cc multiposition_solver.cc
            multiposition_result.cc multiposition_model.cc multiposition_scheme.cc
            stop_noise.cc)
target_link_libraries(gyrocal_analysis_multiposition PUBLIC gyrocal_analysis_base
                      PRIVATE Ceres::ceres Eigen3::Eigen)
gyrocal_add_test(NAME analysis_multiposition_test
                 SOURCES earth_test.cc multiposition_scheme_test.cc multiposition_test.cc
                         multiposition_mc_test.cc stop_noise_test.cc
                 LIBS gyrocal_analysis_multiposition gyrocal::sim_models Eigen3::Eigen
                      Boost::headers)

add_library(gyrocal_analysis INTERFACE)
add_library(gyrocal::analysis ALIAS gyrocal_analysis)
target_link_libraries(gyrocal_analysis INTERFACE gyrocal_analysis_allan gyrocal_analysis_rate
                      gyrocal_analysis_edf gyrocal_analysis_noise_fit gyrocal_analysis_sine
                      gyrocal_analysis_shock gyrocal_analysis_multiposition)

gyrocal_add_test(NAME analysis_uncertainty_test SOURCES uncertainty_test.cc
                 LIBS gyrocal_analysis_base)
gyrocal_add_test(NAME analysis_edf_test SOURCES edf_test.cc LIBS gyrocal_analysis_edf)
gyrocal_add_test(NAME analysis_noise_fit_test SOURCES noise_fit_test.cc
                 LIBS gyrocal_analysis_noise_fit gyrocal_analysis_edf)
gyrocal_add_test(NAME analysis_rate_test SOURCES rate_scale_factor_test.cc
                 LIBS gyrocal_analysis_rate)
gyrocal_add_test(NAME analysis_allan_test
                 SOURCES taus_test.cc allan_kernel_test.cc allan_test.cc
                 LIBS gyrocal_analysis_allan)
add_subdirectory(json)
add_subdirectory(testing)
