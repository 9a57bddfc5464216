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
#include "gyrocal/validation/sim_bench.h"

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

using validation::PacedAcquisition;
using SimRig = validation::SimBench;

// Starts the station of `c` with `dut` mounted (validation::StartSimBench); failures are test
// failures (members null). The station context leaves the sample rate unknown, as an engine
// that has not read the stream yet sees it.
inline SimRig StartRig(sim::SimStationConfig c, Result<std::unique_ptr<sim::SimDut>> dut,
                       bool paced = false) {
  EXPECT_TRUE(dut.ok()) << dut.status();
  if (!dut.ok()) return SimRig{};
  Result<SimRig> r = validation::StartSimBench(std::move(c), *std::move(dut), paced);
  EXPECT_TRUE(r.ok()) << r.status();
  if (!r.ok()) return SimRig{};
  r->station.sample_rate_hz = 0;
  return *std::move(r);
}

// StartRig with the station on a ManualClock that the stream's reader advances
// (PacedAcquisition). Read it through SimRig::stream().
inline SimRig StartPacedRig(sim::SimStationConfig c, Result<std::unique_ptr<sim::SimDut>> dut) {
  return StartRig(std::move(c), std::move(dut), /*paced=*/true);
}

using SimContext = validation::BenchContext;

// Every step in order, then the analysis, as the engine runs a procedure.
inline Result<ProcedureOutput> RunAll(Procedure& p, ProcedureContext& ctx) {
  // One attempt per step: a test sees the first failure.
  GYROCAL_ASSIGN_OR_RETURN(ProcedureOutput out,
                           validation::RunProcedure(p, ctx, /*max_attempts=*/1));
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
