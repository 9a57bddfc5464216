# gyrocal::analysis_testing — test-only, header-only: exact synthetic truth for the analysis
# tests and benchmarks (gyrocal/analysis/testing/half_sine.h). No GTest: the benchmarks use
# it too.
add_library(gyrocal_analysis_testing INTERFACE)
add_library(gyrocal::analysis_testing ALIAS gyrocal_analysis_testing)
target_include_directories(gyrocal_analysis_testing INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
