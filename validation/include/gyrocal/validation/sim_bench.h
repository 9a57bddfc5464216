// A procedure run in process against one simulated station (docs/validation.md): the station
// (loopback Modbus and DDS, as `gyrocal sim` runs it), its table connected, its stream
// subscribed, and the minimal engine side a procedure runs against (no checkpoints, no
// retries). `gyrocal validate` and the server's procedure tests use it.
//
// Thread-safety: one bench per thread; benches with different station ids run side by side.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <stop_token>
#include <string>
#include <vector>

#include "gyrocal/common/clock.h"
#include "gyrocal/common/status.h"
#include "gyrocal/hardware/dds_samples.h"
#include "gyrocal/hardware/modbus_turntable.h"
#include "gyrocal/server/procedure.h"
#include "gyrocal/sim/sim_station.h"

namespace gyrocal::validation {

// An acquisition whose station runs on a ManualClock that moves only as its stream is read:
// before each block it lets the station publish at most kAheadBlocks blocks more than were
// read since the window began. A station far faster than real time then never overruns the
// reader's history (256 blocks) however loaded the machine is, and the records are the same
// as unpaced ones (the station's time is the clock's, scaled by its speed).
class PacedAcquisition final : public hardware::Acquisition {
 public:
  static constexpr std::uint64_t kAheadBlocks = 64;

  // `block_clock_us`: the clock time one block takes (block samples / rate / speed).
  PacedAcquisition(hardware::Acquisition& inner, sim::SimStation& station, ManualClock& clock,
                   std::chrono::microseconds block_clock_us);

  Result<hardware::SampleBlock> Next(std::chrono::milliseconds timeout) override;
  void DiscardBacklog() override;

 private:
  hardware::Acquisition& inner_;
  sim::SimStation& station_;
  ManualClock& clock_;
  std::chrono::microseconds step_;
  std::uint64_t read_ = 0;
};

// A running simulated station with its stream subscribed and its table connected.
struct SimBench {
  // When paced: the station's clock (first, so that it outlives the station) and the stream
  // read through it (last).
  std::unique_ptr<ManualClock> clock;
  server::StationContext station;  // as the engine would see it (capabilities and site)
  std::unique_ptr<hardware::DdsAcquisition> acq;
  std::unique_ptr<sim::SimStation> sim;
  std::unique_ptr<hardware::ModbusTurntable> table;
  std::unique_ptr<PacedAcquisition> paced;
  // The stream a procedure reads: the paced one when there is one.
  hardware::Acquisition& stream() {
    if (paced) return *paced;
    return *acq;
  }
};

// Starts the station of `c` with `dut` mounted, subscribes its stream and connects its table.
// `paced`: the station runs on a ManualClock that the stream's reader advances
// (PacedAcquisition), for stations run so fast (thousands of times real time) that a loaded
// machine could not read their stream in time; read it through SimBench::stream().
Result<SimBench> StartSimBench(sim::SimStationConfig c, std::unique_ptr<sim::SimDut> dut,
                               bool paced);

// The engine's side, minimal: the station's table and stream, no checkpoints; records the
// activities reported.
class BenchContext final : public server::ProcedureContext {
 public:
  BenchContext(hardware::Turntable& t, hardware::Acquisition& a) : table_(t), acq_(a) {}
  hardware::Turntable& table() override { return table_; }
  hardware::Acquisition& acquisition() override { return acq_; }
  std::stop_token stop_token() const override { return stop_.get_token(); }
  void Activity(std::string text) override { activities.push_back(std::move(text)); }
  std::vector<std::string> activities;

 private:
  hardware::Turntable& table_;
  hardware::Acquisition& acq_;
  std::stop_source stop_;
};

// Every step in order, then the analysis, as the engine runs a procedure: a step that
// fails UNAVAILABLE, DEADLINE_EXCEEDED, DATA_LOSS or ABORTED is run again, up to
// `max_attempts` in all, after stopping the table and clearing a latched fault (the
// engine's rule, job_engine.h, without its backoff and checkpoints); `retries` (if given)
// counts the attempts after a first.
// The analysis is AnalyzeWithDut with `dut` (what the store would say about the DUT).
Result<server::ProcedureOutput> RunProcedure(server::Procedure& p, server::ProcedureContext& ctx,
                                             int max_attempts = 3, int* retries = nullptr,
                                             const server::DutContext& dut = {});

}  // namespace gyrocal::validation
