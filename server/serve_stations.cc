// Startup of the configured stations (serve_config.h): store rows, certificates, and the
// engine's hardware factories (Modbus table + DDS acquisition).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <string>
#include <vector>

#include "gyrocal/hardware/dds_samples.h"
#include "gyrocal/hardware/modbus_turntable.h"
#include "gyrocal/server/serve_config.h"

namespace gyrocal::server {

Status ProvisionStations(storage::Store& store, const ServeConfig& config, Clock& clock) {
  for (const ServeStation& s : config.stations) {
    storage::Context ctx{"server", "configured in the server config", clock.NowUs()};
    storage::Station row;
    row.id = s.id;
    row.kind = s.kind;
    row.endpoint = fmt::format("{}:{}", s.modbus_host, s.modbus_port);
    row.job_types = s.job_types;
    row.capabilities_json = nlohmann::json{
        {"acquisition_topic", s.topic},
        {"grating_pitch_deg",
         s.grating_pitch_deg}}.dump();
    Result<storage::Station> have = store.GetStation(s.id);
    if (have.ok()) {
      // The store keeps job types as a set (listed sorted): compare them as sets.
      std::vector<std::string> stored = have->job_types, configured = row.job_types;
      std::sort(stored.begin(), stored.end());
      std::sort(configured.begin(), configured.end());
      if (have->kind != row.kind || have->endpoint != row.endpoint || stored != configured ||
          have->capabilities_json != row.capabilities_json) {
        storage::Context uctx{"server", "changed in the server config", clock.NowUs()};
        Result<storage::Station> up = store.UpdateStation(row, uctx);
        if (up.ok()) {
          spdlog::warn("station {}: updated from the server config", s.id);
        } else {
          spdlog::warn("station {}: the stored row differs from the config and was kept: {}", s.id,
                       up.status().ToString());
        }
      }
    } else if (have.status().code() == StatusCode::kNotFound) {
      GYROCAL_RETURN_IF_ERROR(
          store.CreateStation(row, ctx).status().WithContext("station " + s.id));
    } else {
      return have.status();
    }
    if (!s.certificate) continue;
    GYROCAL_ASSIGN_OR_RETURN(auto refs, store.ListReferenceStandards(s.id));
    bool known = false;
    for (const storage::ReferenceStandard& r : refs)
      known |= r.certificate_number == s.certificate->number;
    if (known) continue;
    storage::ReferenceStandard ref;
    ref.station_id = s.id;
    ref.certificate_number = s.certificate->number;
    ref.issuer = s.certificate->issuer;
    ref.calibrated_on_us = s.certificate->calibrated_on_us;
    ref.due_on_us = s.certificate->due_on_us;
    ref.uncertainty_json =
        nlohmann::json{
            {"statement", fmt::format("relative {:g} (k=1)", s.certificate->relative_uncertainty)},
            {"relative_uncertainty", s.certificate->relative_uncertainty}}
            .dump();
    GYROCAL_RETURN_IF_ERROR(
        store.AddReferenceStandard(ref, ctx).status().WithContext("station " + s.id));
  }
  return Status();
}

namespace {

// The DDS station name of a configured topic (DdsAcquisition adds the prefix again).
std::string DdsStation(const ServeStation& s) {
  constexpr std::string_view kPrefix = "gyrocal_samples_";
  std::string station = s.topic;
  if (station.rfind(kPrefix, 0) == 0) station = station.substr(kPrefix.size());
  return station;
}

}  // namespace

Result<StationTable> ReadStationTable(const ServeStation& s, std::uint64_t owner_id) {
  hardware::ModbusTurntableOptions mo;
  mo.host = s.modbus_host;
  mo.port = s.modbus_port;
  mo.read_only = true;  // a table another server holds is read, never touched
  GYROCAL_ASSIGN_OR_RETURN(auto t, hardware::ModbusTurntable::Connect(mo));
  StationTable out;
  GYROCAL_ASSIGN_OR_RETURN(out.capabilities, t->GetCapabilities());
  GYROCAL_ASSIGN_OR_RETURN(const hardware::TableStatus st, t->ReadStatus());
  if (st.owner_id != 0 && st.owner_id != owner_id) {
    out.held_by = fmt::format("turntable at {}:{} is {}", s.modbus_host, s.modbus_port,
                              hardware::OwnerText(st.owner_id, st.lease_left_s));
  }
  return out;
}

Result<double> ReadStationSampleRate(const ServeStation& s, std::chrono::milliseconds timeout) {
  GYROCAL_ASSIGN_OR_RETURN(auto acq, hardware::DdsAcquisition::Create(DdsStation(s)));
  GYROCAL_RETURN_IF_ERROR(acq->WaitForPublisher(timeout));
  GYROCAL_ASSIGN_OR_RETURN(hardware::SampleBlock b, acq->Next(timeout));
  if (!(b.dt_s > 0)) {
    return DataLossError(fmt::format("station {}: a sample block with dt_s {}", s.id, b.dt_s));
  }
  return 1 / b.dt_s;
}

double ReadSampleRateOrUnknown(const ServeStation& s) {
  Result<double> rate = ReadStationSampleRate(s);
  if (!rate.ok()) {
    spdlog::warn(
        "station {}: sample rate unknown ({}); its jobs' sample_rate_hz and max_record_samples "
        "are checked when their steps start",
        s.id, rate.status().ToString());
    return 0;
  }
  spdlog::info("station {}: samples at {:g} Hz", s.id, *rate);
  return *rate;
}

ServeStations ConnectStations(const ServeConfig& config, std::uint64_t owner_id) {
  ServeStations out;
  for (const ServeStation& s : config.stations) {
    hardware::ModbusTurntableOptions mo;
    mo.host = s.modbus_host;
    mo.port = s.modbus_port;
    mo.owner_id = owner_id;
    StationContext ctx;
    ctx.station_id = s.id;
    ctx.latitude_deg = config.latitude_deg;
    ctx.height_m = config.height_m;
    ctx.heading_deg = config.heading_deg;
    ctx.gravity_mps2 = config.gravity_mps2;
    ctx.latitude_uncertainty_deg = config.latitude_uncertainty_deg;
    ctx.heading_uncertainty_deg = config.heading_uncertainty_deg;
    ctx.limits = config.limits;
    if (s.certificate) {
      ctx.certificate = s.certificate->number;
      ctx.reference_relative_uncertainty = s.certificate->relative_uncertainty;
    }
    ApiStation api;
    api.grating_pitch_deg = s.grating_pitch_deg;
    Result<StationTable> caps = ReadStationTable(s, owner_id);
    std::string held_by;
    if (caps.ok()) {
      ctx.capabilities = caps->capabilities;
      api.reachable = true;
      held_by = caps->held_by;
      spdlog::info("station {}: {} at {}:{}", s.id, caps->capabilities.model, s.modbus_host,
                   s.modbus_port);
      ctx.sample_rate_hz = ReadSampleRateOrUnknown(s);
    } else {
      spdlog::warn(
          "station {}: cannot read capabilities from {}:{} ({}); it takes no jobs until it "
          "can be reached",
          s.id, s.modbus_host, s.modbus_port, caps.status().ToString());
      out.unreachable.push_back(s.id);
    }
    api.context = ctx;
    out.api.push_back(api);
    StationEntry e;
    e.context = ctx;
    e.available = caps.ok();
    e.owner_id = owner_id;
    e.held_by = held_by;
    e.make_table = [mo]() -> Result<std::unique_ptr<hardware::Turntable>> {
      GYROCAL_ASSIGN_OR_RETURN(auto t, hardware::ModbusTurntable::Connect(mo));
      return std::unique_ptr<hardware::Turntable>(std::move(t));
    };
    e.make_acquisition = [dds_station =
                              DdsStation(s)]() -> Result<std::unique_ptr<hardware::Acquisition>> {
      GYROCAL_ASSIGN_OR_RETURN(auto a, hardware::DdsAcquisition::Create(dds_station));
      return std::unique_ptr<hardware::Acquisition>(std::move(a));
    };
    out.entries.emplace(s.id, std::move(e));
  }
  return out;
}

}  // namespace gyrocal::server
