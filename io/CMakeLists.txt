# gyrocal::io — record files: memory-mapped files, CSV and NumPy .npy readers and writers;
# and the file edge that the store shares (atomic_file.h: durable writes, os_error.h: the
# errno → Status map). Depends on gyrocal::common only.
add_library(gyrocal_io STATIC
  mapped_file.cc os_error.cc        # the OS edge: mmap, errno → Status
  py_literal.cc npy.cc csv.cc       # formats (private headers beside the sources)
  data_file.cc                      # the public reader
  atomic_file.cc                    # durable writes (temporary, fsync, rename)
  writers.cc)                       # the public writers
add_library(gyrocal::io ALIAS gyrocal_io)
target_include_directories(gyrocal_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gyrocal_io PUBLIC gyrocal::common)

# gyrocal::io_toml — TOML config files (toml_reader.h), kept apart so gyrocal::io needs no toml++.
add_library(gyrocal_io_toml STATIC toml_reader.cc)
add_library(gyrocal::io_toml ALIAS gyrocal_io_toml)
target_include_directories(gyrocal_io_toml PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gyrocal_io_toml PUBLIC gyrocal::common tomlplusplus::tomlplusplus
                      PRIVATE fmt::fmt)

# The tests also exercise the private format headers (npy.h, csv.h, py_literal.h), which
# they include by relative path from this directory.
gyrocal_add_test(NAME io_test
  SOURCES npy_test.cc py_literal_test.cc csv_test.cc data_file_test.cc writers_test.cc
          mapped_file_test.cc numpy_interop_test.cc atomic_file_test.cc
  LIBS gyrocal::io gyrocal::test_support)
