#include "gyrocal/hardware/acquisition.h"

#include <fmt/format.h>

namespace gyrocal::hardware {

std::optional<std::size_t> SampleBlock::FindChannel(std::string_view name) const {
  for (std::size_t i = 0; i < channels.size(); ++i) {
    if (channels[i].name == name) return i;
  }
  return std::nullopt;
}

SampleView SampleBlock::column(std::size_t c) const {
  GYROCAL_CHECK(c < channels.size(), "SampleBlock::column: no such channel");
  return SampleView(data.data() + c, n_samples, static_cast<std::ptrdiff_t>(channels.size()));
}

Status BlockSequenceChecker::Accept(const SampleBlock& b) {
  ++blocks_;
  const bool first = !started_;
  const std::uint64_t want_seq = next_seq_, want_sample = next_sample_;
  const double want_t = next_t_s_;
  const std::uint64_t old_session = session_;
  const bool same_session = started_ && b.session == session_;
  started_ = true;
  session_ = b.session;
  next_seq_ = b.seq + 1;
  next_sample_ = b.first_sample + b.n_samples;
  next_t_s_ = b.t_end_s();
  dt_s_ = b.dt_s;
  if (first) return Status();
  if (!same_session) {
    ++losses_;
    return DataLossError(fmt::format(
        "station {}: the sample stream restarted (session {:x} → {:x}); samples after t = {:.6f} "
        "s of the old session and before t = {:.6f} s of the new one may be missing",
        b.station, old_session, b.session, want_t, b.t0_s));
  }
  if (b.seq == want_seq && b.first_sample == want_sample) return Status();
  ++losses_;
  if (b.seq > want_seq) {
    return DataLossError(fmt::format(
        "station {}: {} sample block(s) lost (seq {}..{}): samples {}..{}, station time {:.6f} .. "
        "{:.6f} s",
        b.station, b.seq - want_seq, want_seq, b.seq - 1, want_sample, b.first_sample, want_t,
        b.t0_s));
  }
  return DataLossError(fmt::format(
      "station {}: block seq {} arrived out of order (expected {}): samples from t = {:.6f} s "
      "are unreliable",
      b.station, b.seq, want_seq, b.t0_s));
}

}  // namespace gyrocal::hardware
