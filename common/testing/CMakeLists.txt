# gyrocal::test_support — test-only, header-only: a scratch directory per test and whole-file
# byte I/O (gyrocal/testing/files.h). Depends on GTest alone, so the tests of every layer
# may use it without depending on a higher library.
if(GYROCAL_BUILD_TESTS)
  add_library(gyrocal_test_support INTERFACE)
  add_library(gyrocal::test_support ALIAS gyrocal_test_support)
  target_include_directories(gyrocal_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(gyrocal_test_support INTERFACE GTest::gtest)
endif()
