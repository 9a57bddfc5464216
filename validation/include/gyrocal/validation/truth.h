// The validation setups (docs/validation.md "What each procedure is run on"): for each
// procedure, the simulated station and DUT a run uses, the procedure's parameters, and the
// truth of every metric it reports, derived from the simulator's parameters for the run.
//
// The truth of a metric is its definition (docs/methods.md) applied to what the DUT really
// did — its noise-free response to the motion the table really made (the reference errors
// included) — so that a run's error (x − truth) is what its uncertainty must cover: noise,
// the reference standard, resolution.
//
// Pure except for MakeValidationSetup's DUT (a fresh model); thread-safe.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/common/status.h"
#include "gyrocal/server/procedure.h"
#include "gyrocal/sim/dut.h"
#include "gyrocal/sim/sim_station.h"

namespace gyrocal::validation {

// The procedures `gyrocal validate` runs: the job types of the registry.
std::vector<std::string> ValidationProcedures();

struct ValidationSetup {
  sim::SimStationConfig station;  // reference errors drawn from the run's seed
  std::unique_ptr<sim::SimDut> dut;
  nlohmann::json params;  // the procedure's parameters (docs/api.md)
  // What the store would say about the DUT (its model's noise model) for a procedure that
  // asks (Procedure::uses_dut_noise).
  server::DutContext dut_context;
  double certificate_relative = 0;  // the station's certificate, relative, k = 1
  std::string certificate;          // its number, as a station would state it
  // The station on a clock its stream's reader advances (PacedAcquisition): as fast as the
  // machine allows. False: the station runs at its speed on the system clock (stations
  // whose steps time commands against the stream, as a shock's trigger does).
  bool paced = true;
  // Truth of each metric key, from the procedure's output (for metrics whose definition
  // depends on what was measured, e.g. the rates of the steps).
  std::function<std::map<std::string, double>(const server::ProcedureOutput&)> truth;
};

// The setup of run `seed` of `procedure` (a name of ValidationProcedures()), its station
// named `station_id` running at `speed` simulated seconds per clock second (0: the
// procedure's default). INVALID_ARGUMENT for an unknown procedure, listing the known ones.
Result<ValidationSetup> MakeValidationSetup(std::string_view procedure, std::uint64_t seed,
                                            std::string station_id, double speed);

}  // namespace gyrocal::validation
