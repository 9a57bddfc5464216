# gyrocal::analysis_json — the JSON contract of analysis results (docs/analysis-json.md),
# shared by the CLI and the server.
add_library(gyrocal_analysis_json STATIC result_json.cc uncertainty_json.cc sine_json.cc shock_json.cc
            multiposition_json.cc)
add_library(gyrocal::analysis_json ALIAS gyrocal_analysis_json)
target_include_directories(gyrocal_analysis_json PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gyrocal_analysis_json PUBLIC gyrocal::analysis nlohmann_json::nlohmann_json)
