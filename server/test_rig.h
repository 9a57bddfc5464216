// Test-only: simulated stations for the server tests (procedures, job engine, gRPC API),
// over loopback Modbus and DDS, and the minimal engine side a procedure runs against.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <memory>
#include <stop_token>
#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/common/clock.h"
#include "gyrocal/hardware/dds_samples.h"
#include "gyrocal/hardware/modbus_turntable.h"
#include "gyrocal/hardware/testing/turntables.h"
#include "gyrocal/server/job_types.h"
#include "gyrocal/server/procedure.h"
#include "gyrocal/sim/sim_station.h"

namespace gyrocal::server::testing {

// "<tag>_<pid>": a station id (and so a DDS topic) that parallel test processes never share.
inline std::string StationId(std::string_view tag) {
  return std::string(tag) + "_" + std::to_string(::getpid());
}

// A single-axis rate table (position and rate modes, 500 deg/s, 500 deg/s²) sampled at
// `rate_hz` with a physics step of one sample, 200-sample blocks, at latitude 45°.
inline sim::SimStationConfig RateTableConfig(std::string id, double rate_hz, double speed) {
  sim::SimStationConfig c;
  c.id = std::move(id);
  c.table.table.capabilities = hardware::testing::RateTable(500, 500);
  c.sample_rate_hz = rate_hz;
  c.table.physics_step_s = 1 / rate_hz;
  c.table.speed = speed;
  c.block_samples = 200;
  c.site.latitude_deg = 45;
  return c;
}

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
                   std::chrono::microseconds block_clock_us)
      : inner_(inner), station_(station), clock_(clock), step_(block_clock_us * 8) {}

  Result<hardware::SampleBlock> Next(std::chrono::milliseconds timeout) override {
    while (station_.blocks_published() < read_ + kAheadBlocks) {
      // Once the physics waits on the clock again it has run what the last move gave it.
      if (!SystemClock::Instance().WaitFor([&] { return clock_.waiters() >= 1; },
                                           std::chrono::seconds(30), {},
                                           std::chrono::microseconds(100))) {
        break;  // the station is gone: the read below reports it
      }
      clock_.Advance(step_);
    }
    Result<hardware::SampleBlock> b = inner_.Next(timeout);
    if (b.ok()) ++read_;
    return b;
  }
  void DiscardBacklog() override {
    inner_.DiscardBacklog();
    read_ = station_.blocks_published();
  }

 private:
  hardware::Acquisition& inner_;
  sim::SimStation& station_;
  ManualClock& clock_;
  std::chrono::microseconds step_;
  std::uint64_t read_ = 0;
};

// A running simulated station with its stream subscribed and its table connected.
struct SimRig {
  // With StartPacedRig: the station's clock (first, so that it outlives the station) and
  // the stream read through it (last).
  std::unique_ptr<ManualClock> clock;
  StationContext station;  // as the engine would see it (capabilities and site)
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

// Starts the station of `c` with `dut` mounted; failures are test failures (members null).
inline SimRig StartRig(sim::SimStationConfig c, Result<std::unique_ptr<sim::SimDut>> dut) {
  SimRig r;
  EXPECT_TRUE(dut.ok()) << dut.status();
  if (!dut.ok()) return r;
  auto acq = hardware::DdsAcquisition::Create(c.id);
  EXPECT_TRUE(acq.ok()) << acq.status();
  if (acq.ok()) r.acq = *std::move(acq);
  r.station.station_id = c.id;
  r.station.capabilities = c.table.table.capabilities;
  r.station.latitude_deg = c.site.latitude_deg;
  r.station.height_m = c.site.height_m;
  r.station.heading_deg = c.site.heading_deg;
  auto st = sim::SimStation::Start(std::move(c), *std::move(dut));
  EXPECT_TRUE(st.ok()) << st.status();
  if (!st.ok()) return r;
  r.sim = *std::move(st);
  hardware::ModbusTurntableOptions mo;
  mo.port = r.sim->modbus_port();
  auto t = hardware::ModbusTurntable::Connect(mo);
  EXPECT_TRUE(t.ok()) << t.status();
  if (t.ok()) r.table = *std::move(t);
  return r;
}

// StartRig with the station on a ManualClock that the stream's reader advances
// (PacedAcquisition): for stations run so fast (thousands of times real time) that a loaded
// machine could not read their stream in time. Read it through SimRig::stream().
inline SimRig StartPacedRig(sim::SimStationConfig c, Result<std::unique_ptr<sim::SimDut>> dut) {
  auto clock = std::make_unique<ManualClock>(0);
  c.table.clock = clock.get();
  const auto block_us = std::chrono::microseconds(static_cast<std::int64_t>(
      1e6 * static_cast<double>(c.block_samples) / c.sample_rate_hz / c.table.speed));
  SimRig r = StartRig(std::move(c), std::move(dut));
  r.clock = std::move(clock);
  if (r.acq && r.sim) {
    r.paced = std::make_unique<PacedAcquisition>(*r.acq, *r.sim, *r.clock,
                                                 std::max(block_us, std::chrono::microseconds(1)));
  }
  return r;
}

// The engine's side, minimal: the station's table and stream, no checkpoints; records the
// activities reported.
class SimContext final : public ProcedureContext {
 public:
  SimContext(hardware::Turntable& t, hardware::Acquisition& a) : table_(t), acq_(a) {}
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

// Every step in order, then the analysis, as the engine runs a procedure.
inline Result<ProcedureOutput> RunAll(Procedure& p, ProcedureContext& ctx) {
  std::vector<StepData> steps;
  for (int i = 0; i < static_cast<int>(p.steps().size()); ++i) {
    GYROCAL_ASSIGN_OR_RETURN(StepData d, p.RunStep(i, ctx));
    steps.push_back(std::move(d));
  }
  GYROCAL_ASSIGN_OR_RETURN(ProcedureOutput out, p.Analyze(steps));
  // Every metric is one the registry declares for the type (docs/api.md "Metric keys").
  const JobTypeInfo* type = FindJobType(p.type());
  EXPECT_NE(type, nullptr) << "no registry entry for " << p.type();
  for (const MetricValue& m : out.metrics) {
    if (type) {
      EXPECT_TRUE(IsMetricKeyOf(*type, m.metric)) << p.type() << ": " << m.metric;
    }
  }
  return out;
}

// The metric `key` of an output, or null.
inline const MetricValue* FindMetric(const ProcedureOutput& o, std::string_view key) {
  for (const MetricValue& m : o.metrics) {
    if (m.metric == key) return &m;
  }
  return nullptr;
}

}  // namespace gyrocal::server::testing
