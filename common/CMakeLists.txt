# gyrocal::common — shared value types every layer may use: Status/Result, CHECK,
# SampleView, HugeBuffer, Executor, UTC time text, Clock, failpoints. No third-party
# dependencies.
add_library(gyrocal_common STATIC status.cc huge_buffer.cc executor.cc utc_time.cc clock.cc
            failpoint.cc)
add_library(gyrocal::common ALIAS gyrocal_common)
target_include_directories(gyrocal_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gyrocal_common PUBLIC Threads::Threads)

gyrocal_add_test(NAME common_test
  SOURCES status_test.cc huge_buffer_test.cc executor_test.cc sample_view_test.cc
          utc_time_test.cc clock_test.cc failpoint_test.cc
  LIBS gyrocal::common)

add_subdirectory(testing)
