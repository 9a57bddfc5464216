#include "gyrocal/validation/sim_bench.h"

#include <algorithm>

namespace gyrocal::validation {

PacedAcquisition::PacedAcquisition(hardware::Acquisition& inner, sim::SimStation& station,
                                   ManualClock& clock, std::chrono::microseconds block_clock_us)
    : inner_(inner), station_(station), clock_(clock), step_(block_clock_us * 8) {}

Result<hardware::SampleBlock> PacedAcquisition::Next(std::chrono::milliseconds timeout) {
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

void PacedAcquisition::DiscardBacklog() {
  inner_.DiscardBacklog();
  read_ = station_.blocks_published();
}

Result<SimBench> StartSimBench(sim::SimStationConfig c, std::unique_ptr<sim::SimDut> dut,
                               bool paced) {
  SimBench b;
  std::chrono::microseconds block_us{0};
  if (paced) {
    b.clock = std::make_unique<ManualClock>(0);
    c.table.clock = b.clock.get();
    block_us = std::chrono::microseconds(static_cast<std::int64_t>(
        1e6 * static_cast<double>(c.block_samples) / c.sample_rate_hz / c.table.speed));
  }
  GYROCAL_ASSIGN_OR_RETURN(b.acq, hardware::DdsAcquisition::Create(c.id));
  b.station.station_id = c.id;
  b.station.capabilities = c.table.table.capabilities;
  b.station.latitude_deg = c.site.latitude_deg;
  b.station.height_m = c.site.height_m;
  b.station.heading_deg = c.site.heading_deg;
  b.station.gravity_mps2 = c.site.gravity_mps2;
  b.station.sample_rate_hz = c.sample_rate_hz;
  GYROCAL_ASSIGN_OR_RETURN(b.sim, sim::SimStation::Start(std::move(c), std::move(dut)));
  hardware::ModbusTurntableOptions mo;
  mo.port = b.sim->modbus_port();
  GYROCAL_ASSIGN_OR_RETURN(b.table, hardware::ModbusTurntable::Connect(mo));
  if (paced) {
    b.paced = std::make_unique<PacedAcquisition>(*b.acq, *b.sim, *b.clock,
                                                 std::max(block_us, std::chrono::microseconds(1)));
  }
  return b;
}

Result<server::ProcedureOutput> RunProcedure(server::Procedure& p, server::ProcedureContext& ctx,
                                             int max_attempts, int* retries,
                                             const server::DutContext& dut) {
  std::vector<server::StepData> steps;
  for (int i = 0; i < static_cast<int>(p.steps().size()); ++i) {
    for (int attempt = 1;; ++attempt) {
      Result<server::StepData> d = p.RunStep(i, ctx);
      if (d.ok()) {
        steps.push_back(*std::move(d));
        break;
      }
      if (!server::IsRetryableStepError(d.status().code()) || attempt >= max_attempts) {
        return d.status();
      }
      // As the engine does before another attempt: the table stopped, a latched fault (a
      // heartbeat the loaded machine delivered late) cleared.
      (void)ctx.table().Stop();
      (void)ctx.table().ResetFault();
      if (retries) ++*retries;
    }
  }
  return p.AnalyzeWithDut(steps, dut);
}

}  // namespace gyrocal::validation
