# Google Benchmark targets (not tests; no test asserts a time). See docs/performance.md.
find_package(benchmark REQUIRED CONFIG)

add_executable(oadev_bench oadev_bench.cc)
target_link_libraries(oadev_bench PRIVATE gyrocal::analysis benchmark::benchmark)

add_executable(sine_bench sine_bench.cc)
target_link_libraries(sine_bench PRIVATE gyrocal::analysis benchmark::benchmark)

add_executable(shock_bench shock_bench.cc)
target_link_libraries(shock_bench PRIVATE gyrocal::analysis gyrocal::analysis_testing
                                          benchmark::benchmark)

add_executable(multiposition_bench multiposition_bench.cc)
target_link_libraries(multiposition_bench PRIVATE gyrocal::analysis benchmark::benchmark)

# Throughput of the simulated lab (not Google Benchmark: a search over --speed).
add_executable(sim_stream_bench sim_stream_bench.cc)
target_link_libraries(sim_stream_bench PRIVATE gyrocal::sim_lab gyrocal::hardware
                                               gyrocal::hardware_testing)

# The service API over loopback gRPC and the SQLite store (docs/performance.md, Service API).
add_executable(api_bench api_bench.cc)
target_link_libraries(api_bench PRIVATE gyrocal::server_grpc gyrocal::serve_config gyrocal::api_grpc
                                        gyrocal::storage gyrocal::hardware_testing benchmark::benchmark)
