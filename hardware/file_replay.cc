#include "gyrocal/hardware/file_replay.h"

#include <fmt/format.h>

#include <cmath>

#include "gyrocal/hardware/dds_samples.h"
#include "gyrocal/io/data_file.h"

namespace gyrocal::hardware {

Status FileReplayOptions::Validate() const {
  if (path.empty()) return InvalidArgumentError("replay: no file given");
  if (block_samples == 0) return InvalidArgumentError("replay: block_samples must be >= 1");
  if (sample_rate_hz < 0 || !std::isfinite(sample_rate_hz)) {
    return InvalidArgumentError(fmt::format("replay: bad sample rate {} Hz", sample_rate_hz));
  }
  return SampleTopicName(station).status();
}

class FileReplayAcquisition::Impl {
 public:
  Impl(io::DataFile f, FileReplayOptions o) : file(std::move(f)), opt(std::move(o)) {}
  io::DataFile file;
  FileReplayOptions opt;
  std::vector<std::size_t> cols;  // file columns that are channels
  std::vector<ChannelInfo> channels;
  double t0_s = 0, dt_s = 0;
  std::size_t next = 0;
  std::uint64_t seq = 0;
};

Result<std::unique_ptr<FileReplayAcquisition>> FileReplayAcquisition::Open(
    FileReplayOptions options) {
  GYROCAL_RETURN_IF_ERROR(options.Validate());
  GYROCAL_ASSIGN_OR_RETURN(io::DataFile file, io::DataFile::Open(options.path));
  auto impl = std::make_unique<Impl>(std::move(file), std::move(options));
  io::DataFile& f = impl->file;
  std::optional<std::size_t> tcol;
  if (f.has_named_columns()) {
    for (std::size_t c = 0; c < f.columns(); ++c) {
      if (f.column_names()[c] == impl->opt.time_column) tcol = c;
    }
  }
  if (f.rows() == 0) return InvalidArgumentError(fmt::format("{}: no samples", f.path()));
  if (tcol) {
    GYROCAL_ASSIGN_OR_RETURN(SampleView t, f.Column(*tcol));
    impl->t0_s = t[0];
    impl->dt_s = f.rows() > 1 ? (t[f.rows() - 1] - t[0]) / static_cast<double>(f.rows() - 1) : 0;
    if (!(impl->dt_s > 0)) {
      return InvalidArgumentError(
          fmt::format("{}: column {} must increase (need at least two samples)", f.path(),
                      impl->opt.time_column));
    }
    for (std::size_t i = 1; i < f.rows(); ++i) {
      const double expect = impl->t0_s + static_cast<double>(i) * impl->dt_s;
      if (std::abs(t[i] - expect) > 1e-6 * impl->dt_s + 1e-12 * std::abs(expect)) {
        return InvalidArgumentError(fmt::format(
            "{}: {} is not uniform at row {} ({} s, expected {} s for a period of {} s)", f.path(),
            impl->opt.time_column, i + 1, t[i], expect, impl->dt_s));
      }
    }
  } else {
    if (!(impl->opt.sample_rate_hz > 0)) {
      return InvalidArgumentError(
          fmt::format("{}: no '{}' column; give the sample rate", f.path(), impl->opt.time_column));
    }
    impl->dt_s = 1.0 / impl->opt.sample_rate_hz;
  }
  for (std::size_t c = 0; c < f.columns(); ++c) {
    if (tcol && c == *tcol) continue;
    const std::size_t k = impl->cols.size();
    impl->cols.push_back(c);
    impl->channels.push_back({f.has_named_columns() ? f.column_names()[c] : fmt::format("c{}", c),
                              k < impl->opt.units.size() ? impl->opt.units[k] : std::string()});
  }
  if (impl->cols.empty()) return InvalidArgumentError(fmt::format("{}: no channels", f.path()));
  if (!impl->opt.units.empty() && impl->opt.units.size() != impl->cols.size()) {
    return InvalidArgumentError(fmt::format("{}: {} units given for {} channels", f.path(),
                                            impl->opt.units.size(), impl->cols.size()));
  }
  return std::unique_ptr<FileReplayAcquisition>(new FileReplayAcquisition(std::move(impl)));
}

FileReplayAcquisition::FileReplayAcquisition(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
FileReplayAcquisition::~FileReplayAcquisition() = default;

std::size_t FileReplayAcquisition::total_samples() const { return impl_->file.rows(); }

Result<SampleBlock> FileReplayAcquisition::Next(std::chrono::milliseconds) {
  Impl& m = *impl_;
  if (m.next >= m.file.rows()) {
    return OutOfRangeError(
        fmt::format("{}: end of the recording ({} samples)", m.file.path(), m.file.rows()));
  }
  SampleBlock b;
  b.station = m.opt.station;
  b.session = 1;
  b.seq = m.seq++;
  b.first_sample = m.next;
  b.t0_s = m.t0_s + static_cast<double>(m.next) * m.dt_s;
  b.dt_s = m.dt_s;
  b.channels = m.channels;
  b.n_samples = std::min(m.opt.block_samples, m.file.rows() - m.next);
  b.data.resize(b.n_samples * m.cols.size());
  for (std::size_t k = 0; k < m.cols.size(); ++k) {
    GYROCAL_ASSIGN_OR_RETURN(SampleView col, m.file.Column(m.cols[k]));
    for (std::size_t i = 0; i < b.n_samples; ++i) {
      b.data[i * m.cols.size() + k] = col[m.next + i];
    }
  }
  m.next += b.n_samples;
  return b;
}

}  // namespace gyrocal::hardware
