# gyrocal::storage — the durable store (docs/storage.md): the Store interface and its
# SQLite implementation (migrations, audit chain, content-addressed blobs).
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED)

add_library(gyrocal_storage STATIC
  types.cc canonical.cc blob_files.cc sqlite_db.cc sqlite_schema.cc
  sqlite_store.cc sqlite_stations.cc sqlite_jobs.cc sqlite_steps.cc sqlite_results.cc
  sqlite_blob_stream.cc sqlite_verify.cc)
add_library(gyrocal::storage ALIAS gyrocal_storage)
target_include_directories(gyrocal_storage PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# gyrocal::io: blob files are written with its durable writes and errno → Status map, and
# mapped for MapBlob.
target_link_libraries(gyrocal_storage PUBLIC gyrocal::common
                      PRIVATE gyrocal::io SQLite::SQLite3 OpenSSL::Crypto
                              nlohmann_json::nlohmann_json)

# The Store suite (store_test_suite.h) instantiated for SQLite, plus SQLite-only tests
# that reach under the store with raw SQL, and the blob files on their own.
gyrocal_add_test(NAME storage_test
  SOURCES store_test_suite.cc store_jobs_test_suite.cc sqlite_store_test.cc canonical_test.cc
          blob_files_test.cc
  LIBS gyrocal::storage gyrocal::test_support SQLite::SQLite3 Threads::Threads)
