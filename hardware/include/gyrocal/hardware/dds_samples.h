// The Cyclone DDS transport of sample blocks (docs/dds.md): a publisher for stations and an
// Acquisition for consumers. Topic "gyrocal_samples_<station>", type gyrocal::dds::SampleBlock
// (api/dds/gyrocal_samples.idl), reliable, keep-last 256 blocks on both sides: a consumer that
// falls further behind loses blocks, and the sequence numbers make that loss visible.
//
// CYCLONEDDS_URI must pin DDS to loopback in tests and on single-machine labs (see
// deploy/env.sh). One DDS participant per process and domain is shared by every publisher
// and subscriber (auto participant indices are limited per host).
//
// DdsAcquisition measures its timeouts (Next's block timeout, WaitForPublisher) on the Clock
// it was created with: on a ManualClock a stalled stream is DEADLINE_EXCEEDED once the test
// has moved the clock past the timeout (blocks still arrive in real time).
//
// Thread-safety: a publisher may be used from one thread at a time; DdsAcquisition follows
// the Acquisition contract (one consumer thread).
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "gyrocal/common/clock.h"
#include "gyrocal/common/status.h"
#include "gyrocal/hardware/acquisition.h"

namespace gyrocal::hardware {

// "gyrocal_samples_" + station (INVALID_ARGUMENT unless the id is [A-Za-z0-9_]{1,64}).
Result<std::string> SampleTopicName(std::string_view station);

class DdsSamplePublisher {
 public:
  static Result<std::unique_ptr<DdsSamplePublisher>> Create(std::string station,
                                                            std::vector<ChannelInfo> channels,
                                                            int domain_id = 0);
  ~DdsSamplePublisher();  // waits briefly for acknowledgements, then deletes the writer

  // Publishes n_samples rows (row-major, n_samples × channels) starting at station time
  // t0_s with period dt_s. The session, seq and first_sample numbering is the publisher's.
  Status Publish(double t0_s, double dt_s, std::span<const double> rows);

  // Test hook (fault injection): the next `n` blocks get their numbers but are not sent.
  void DropNext(std::uint64_t n) { drop_ += n; }
  // Number of subscribers currently matched.
  int matched_readers() const;
  std::uint64_t session() const { return session_; }

 private:
  class Impl;
  explicit DdsSamplePublisher(std::unique_ptr<Impl> impl, std::uint64_t session);
  std::unique_ptr<Impl> impl_;
  std::uint64_t session_;
  std::uint64_t drop_ = 0;
};

class DdsAcquisition final : public Acquisition {
 public:
  // `clock` must outlive the acquisition.
  static Result<std::unique_ptr<DdsAcquisition>> Create(std::string station, int domain_id = 0,
                                                        Clock& clock = SystemClock::Instance());
  ~DdsAcquisition() override;
  Result<SampleBlock> Next(std::chrono::milliseconds timeout) override;
  // Takes and drops every block in the reader's history, and restarts the sequence check.
  void DiscardBacklog() override;
  // Blocks until a publisher is matched or the timeout passes (DEADLINE_EXCEEDED).
  Status WaitForPublisher(std::chrono::milliseconds timeout);
  const BlockSequenceChecker& checker() const { return checker_; }

 private:
  class Impl;
  DdsAcquisition(std::unique_ptr<Impl> impl, Clock& clock);
  std::unique_ptr<Impl> impl_;
  Clock& clock_;
  BlockSequenceChecker checker_;
  std::optional<SampleBlock> pending_;
};

}  // namespace gyrocal::hardware
