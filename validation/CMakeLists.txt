# gyrocal::validation — procedures run in process against the simulated lab and compared with
# its truth: the bench (one station, its table and stream) and the campaigns of
# `gyrocal validate` (docs/validation.md).
add_library(gyrocal_validation STATIC sim_bench.cc campaign.cc truth.cc)
add_library(gyrocal::validation ALIAS gyrocal_validation)
target_include_directories(gyrocal_validation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gyrocal_validation PUBLIC gyrocal::server gyrocal::sim_lab gyrocal::hardware
                      nlohmann_json::nlohmann_json
                      PRIVATE gyrocal::analysis gyrocal::sim_models fmt::fmt Threads::Threads)

gyrocal_add_test(NAME validation_test SOURCES campaign_test.cc truth_test.cc
                 LIBS gyrocal::validation gyrocal::sim_lab gyrocal::sim_models gyrocal::analysis)
