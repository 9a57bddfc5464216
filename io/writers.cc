#include "gyrocal/io/writers.h"

#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <string_view>

#include "gyrocal/common/sample_view.h"
#include "gyrocal/io/atomic_file.h"
#include "npy.h"

namespace gyrocal::io {

namespace {

// CSV output is formatted into a buffer of about this size, then written in one call.
constexpr std::size_t kCsvFlushBytes = std::size_t{1} << 20;

template <typename T>
Status WriteNpyImpl(const std::string& path, std::span<const T> data,
                    std::span<const std::size_t> shape) {
  const std::string shape_text = internal::NpyShapeString(shape);
  std::size_t samples = shape[0];
  if (shape.size() == 2) {
    if (shape[1] != 0 && shape[0] > std::numeric_limits<std::size_t>::max() / shape[1]) {
      return InvalidArgumentError("cannot write '" + path + "': shape " + shape_text +
                                  " is too large");
    }
    samples *= shape[1];
  }
  if (samples != data.size()) {
    return InvalidArgumentError("cannot write '" + path + "': shape " + shape_text + " holds " +
                                std::to_string(samples) + " samples, got " +
                                std::to_string(data.size()));
  }
  const ScalarType type = sizeof(T) == 8 ? ScalarType::kFloat64 : ScalarType::kFloat32;
  GYROCAL_ASSIGN_OR_RETURN(AtomicFileWriter out, AtomicFileWriter::Create(path));
  GYROCAL_RETURN_IF_ERROR(out.Append(internal::MakeNpyHeader(type, shape)));
  // The host is little-endian (static_assert in npy.cc), so the samples are '<' as they are.
  GYROCAL_RETURN_IF_ERROR(out.Append(
      std::string_view(reinterpret_cast<const char*>(data.data()), data.size() * sizeof(T))));
  return out.Commit();
}

Status CheckCsvArguments(const std::string& path, const std::vector<std::string>& names,
                         const std::vector<std::span<const double>>& columns) {
  const std::string where = "cannot write '" + path + "': ";
  if (names.size() != columns.size()) {
    return InvalidArgumentError(where + std::to_string(names.size()) + " names for " +
                                std::to_string(columns.size()) + " columns");
  }
  if (names.empty()) return InvalidArgumentError(where + "no columns");
  for (std::size_t c = 0; c < names.size(); ++c) {
    const std::string& n = names[c];
    const bool padded = !n.empty() && (n.front() == ' ' || n.front() == '\t' || n.back() == ' ' ||
                                       n.back() == '\t');
    if (padded || n.find_first_of(",\"\r\n") != std::string::npos) {
      return InvalidArgumentError(where + "column name '" + n +
                                  "' would not read back (no ',', '\"', line breaks or "
                                  "surrounding spaces)");
    }
    if (columns[c].size() != columns[0].size()) {
      return InvalidArgumentError(where + "column '" + n + "' has " +
                                  std::to_string(columns[c].size()) + " values, column '" +
                                  names[0] + "' has " + std::to_string(columns[0].size()));
    }
    for (std::size_t r = 0; r < columns[c].size(); ++r) {
      if (!std::isfinite(columns[c][r])) {
        return InvalidArgumentError(where + "column '" + n + "' row " + std::to_string(r) +
                                    " is not finite; CSV records hold finite numbers only");
      }
    }
  }
  return Status::Ok();
}

}  // namespace

Status WriteNpy(const std::string& path, std::span<const double> data, std::size_t rows,
                std::size_t cols) {
  const std::array<std::size_t, 2> shape{rows, cols};
  return WriteNpyImpl<double>(path, data, shape);
}

Status WriteNpy(const std::string& path, std::span<const float> data, std::size_t rows,
                std::size_t cols) {
  const std::array<std::size_t, 2> shape{rows, cols};
  return WriteNpyImpl<float>(path, data, shape);
}

Status WriteNpy(const std::string& path, std::span<const double> data) {
  const std::array<std::size_t, 1> shape{data.size()};
  return WriteNpyImpl<double>(path, data, shape);
}

Status WriteNpy(const std::string& path, std::span<const float> data) {
  const std::array<std::size_t, 1> shape{data.size()};
  return WriteNpyImpl<float>(path, data, shape);
}

Status WriteCsv(const std::string& path, const std::vector<std::string>& names,
                const std::vector<std::span<const double>>& columns) {
  GYROCAL_RETURN_IF_ERROR(CheckCsvArguments(path, names, columns));
  GYROCAL_ASSIGN_OR_RETURN(AtomicFileWriter out, AtomicFileWriter::Create(path));
  std::string buffer;
  buffer.reserve(kCsvFlushBytes + 4096);
  for (std::size_t c = 0; c < names.size(); ++c) {
    if (c > 0) buffer += ',';
    buffer += names[c];
  }
  buffer += '\n';
  // Shortest round-trip form is at most 24 characters ("-2.2250738585072014e-308").
  char cell[32];
  const std::size_t rows = columns[0].size();
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < columns.size(); ++c) {
      if (c > 0) buffer += ',';
      const auto [end, ec] = std::to_chars(cell, cell + sizeof cell, columns[c][r]);
      GYROCAL_CHECK(ec == std::errc(), "to_chars of a double overflowed 32 chars");
      buffer.append(cell, end);
    }
    buffer += '\n';
    if (buffer.size() >= kCsvFlushBytes) {
      GYROCAL_RETURN_IF_ERROR(out.Append(buffer));
      buffer.clear();
    }
  }
  GYROCAL_RETURN_IF_ERROR(out.Append(buffer));
  return out.Commit();
}

Status WriteTextFile(const std::string& path, std::string_view text) {
  return WriteFileAtomically(path, text);
}

}  // namespace gyrocal::io
