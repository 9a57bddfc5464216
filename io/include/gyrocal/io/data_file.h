// DataFile: a column-oriented record file, opened for reading by the offline tools and
// the file replay source (hardware/file_replay.h).
//
// Formats (chosen by extension: ".npy" is NumPy, anything else is CSV):
//   CSV  — first row is a header of column names; ',' separated (surrounding spaces and
//          a trailing '\r' are ignored); every row has as many cells as the header.
//          Cells are parsed with std::from_chars; "nan"/"inf" and non-numeric cells are
//          errors that name the line (1-based, header = line 1) and the column.
//   .npy — format versions 1.0, 2.0 and 3.0; little-endian float32 ('<f4') or float64
//          ('<f8'); 1-D (one column) or 2-D, C order (Fortran order also accepted);
//          columns are named "0", "1", ... Read in place from a memory map.
//
// A CSV column is parsed when it is first asked for and kept; .npy columns are views
// into the mapping. Thread-safety: not thread-safe (lazy parsing); use from one thread.
#pragma once

#include <cstddef>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/common/sample_view.h"
#include "gyrocal/common/status.h"

namespace gyrocal::io {

enum class FileFormat { kCsv, kNpy };

class DataFile {
 public:
  ~DataFile();
  DataFile(DataFile&&) noexcept;
  DataFile& operator=(DataFile&&) noexcept;

  // Errors: NOT_FOUND, PERMISSION_DENIED; INVALID_ARGUMENT for a malformed header, an
  // unsupported dtype/shape, an empty CSV, or a row whose cell count differs from the
  // header ("line 7 has 3 cells, the header has 2").
  static Result<DataFile> Open(const std::string& path);

  const std::string& path() const;
  FileFormat format() const;
  std::size_t rows() const;
  std::size_t columns() const;
  // CSV: header names; .npy: "0", "1", ...
  const std::vector<std::string>& column_names() const;
  bool has_named_columns() const;  // true for CSV

  // Resolves a column given by name or by 0-based index ("2"). A name that is also a
  // valid index resolves as a name first. Errors: NOT_FOUND listing the available columns;
  // INVALID_ARGUMENT when several columns carry that name (pick one by index then).
  Result<std::size_t> ResolveColumn(std::string_view spec) const;
  // The only column, or INVALID_ARGUMENT listing the columns when there are several
  // ("pick one with --column").
  Result<std::size_t> SingleColumn() const;

  // A view of a column, valid while this DataFile lives (also across a move of it). CSV:
  // parses the column on first use into a contiguous float64 array kept until the
  // DataFile goes; errors: INVALID_ARGUMENT naming line and column of an empty,
  // non-numeric, out-of-range or non-finite cell. .npy: a view into the mapping (strided
  // for a C-order 2-D file, float32 for '<f4'); no validation here (the analyses reject
  // non-finite samples themselves). A .npy whose data are not aligned to the element size
  // (numpy never writes one) is converted once into a kept float64 copy instead.
  // OUT_OF_RANGE when index >= columns().
  Result<SampleView> Column(std::size_t index);

  // Copies column `index` into dst[0..rows) as double. For .npy the pages of the mapping
  // already copied are released as it goes, so converting a float32 or strided column
  // needs little more than dst itself. Errors as Column(); INVALID_ARGUMENT when
  // dst.size() != rows(). After an error dst may be partly written.
  Status CopyColumn(std::size_t index, std::span<double> dst);

  // True when Column(index) would be a contiguous float64 view into the file mapping.
  bool IsContiguousFloat64(std::size_t index) const;

  struct Impl;

 private:
  explicit DataFile(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace gyrocal::io
