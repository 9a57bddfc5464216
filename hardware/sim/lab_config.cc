#include "gyrocal/sim/lab_config.h"

#include <fmt/format.h>

#include <fstream>
#include <sstream>

#include "gyrocal/io/toml_reader.h"
#include "gyrocal/sim/presets.h"
#include "gyrocal/sim/random.h"

namespace gyrocal::sim {

namespace {

using Reader = io::TomlReader;

std::string Where(const toml::node& n, std::string_view source) { return io::TomlWhere(n, source); }

hardware::AxisLimits Axis(double rate, double accel) {
  hardware::AxisLimits a;
  a.max_rate_dps = rate;
  a.max_accel_dps2 = accel;
  return a;
}

// Kind defaults: capabilities, kinematics, rates, encoder.
Status ApplyKind(const std::string& kind, StationSpec* s, std::string_view where) {
  SimStationConfig& c = s->config;
  hardware::Capabilities& caps = c.table.table.capabilities;
  caps.vendor = "gyrocal-sim";
  caps.firmware = "sim-1";
  if (kind == "rate_table") {
    caps.model = "single-axis rate table";
    caps.mode_support = hardware::kSupportsPosition | hardware::kSupportsRate;
    caps.axes = {Axis(1000, 500)};
    c.axes = {{0, 0, 1}};
    c.sample_rate_hz = 1000;
    c.table.physics_step_s = 1e-3;
  } else if (kind == "position_table") {
    caps.model = "three-axis position/rate table";
    caps.mode_support = hardware::kSupportsPosition | hardware::kSupportsRate;
    caps.axes = {Axis(300, 200), Axis(300, 200), Axis(300, 200)};
    c.axes = {{0, 0, 1}, {1, 0, 0}, {0, 0, 1}};
    c.sample_rate_hz = 100;
    c.table.physics_step_s = 1e-3;
    s->dut.model = "imu";
    s->dut.preset = "tactical";
  } else if (kind == "vibration_exciter") {
    caps.model = "angular vibration exciter";
    caps.mode_support = hardware::kSupportsSine | hardware::kSupportsPosition;
    hardware::AxisLimits a = Axis(600, 2e6);
    a.continuous = false;
    a.min_angle_deg = -20;
    a.max_angle_deg = 20;
    a.sine_min_hz = 0.5;
    a.sine_max_hz = 500;
    a.sine_max_amplitude_deg = 5;
    caps.axes = {a};
    c.axes = {{0, 0, 1}};
    c.sample_rate_hz = 10000;
    c.table.physics_step_s = 2e-5;
    s->dut.preset = "tactical";
  } else if (kind == "shock_table") {
    caps.model = "angular shock table";
    caps.mode_support = hardware::kSupportsShock | hardware::kSupportsPosition;
    hardware::AxisLimits a = Axis(1000, 1e5);
    a.continuous = false;
    a.min_angle_deg = -180;
    a.max_angle_deg = 180;
    a.shock_max_peak_dps2 = 20000;
    a.shock_min_width_s = 0.005;
    a.shock_max_width_s = 0.150;
    caps.axes = {a};
    caps.has_quadrature_output = true;
    c.axes = {{0, 0, 1}};
    c.sample_rate_hz = 20000;
    c.table.physics_step_s = 5e-5;
    c.encoder.quadrature = true;
    c.encoder.pitch_deg = 0.1;
    c.table.table.shock_plateau_s = 0.2;
    s->dut.preset = "tactical";
  } else {
    return InvalidArgumentError(
        fmt::format("{}: unknown station kind '{}' (rate_table, position_table, vibration_exciter, "
                    "shock_table)",
                    where, kind));
  }
  return Status();
}

Status ReadLimits(const toml::table& t, std::string_view src, const std::string& ctx,
                  hardware::Capabilities* caps) {
  Reader r(t, src, ctx);
  for (hardware::AxisLimits& a : caps->axes) {
    GYROCAL_RETURN_IF_ERROR(r.Number("max_rate_dps", &a.max_rate_dps));
    GYROCAL_RETURN_IF_ERROR(r.Number("max_accel_dps2", &a.max_accel_dps2));
    GYROCAL_RETURN_IF_ERROR(r.Number("sine_min_hz", &a.sine_min_hz));
    GYROCAL_RETURN_IF_ERROR(r.Number("sine_max_hz", &a.sine_max_hz));
    GYROCAL_RETURN_IF_ERROR(r.Number("sine_max_amplitude_deg", &a.sine_max_amplitude_deg));
    GYROCAL_RETURN_IF_ERROR(r.Number("shock_max_peak_dps2", &a.shock_max_peak_dps2));
    GYROCAL_RETURN_IF_ERROR(r.Number("shock_min_width_s", &a.shock_min_width_s));
    GYROCAL_RETURN_IF_ERROR(r.Number("shock_max_width_s", &a.shock_max_width_s));
    GYROCAL_RETURN_IF_ERROR(r.Number("min_angle_deg", &a.min_angle_deg));
    GYROCAL_RETURN_IF_ERROR(r.Number("max_angle_deg", &a.max_angle_deg));
  }
  std::string model = caps->model;
  GYROCAL_RETURN_IF_ERROR(r.String("model", &caps->model));
  GYROCAL_RETURN_IF_ERROR(r.String("serial", &caps->serial));
  return r.Finish();
}

Status ReadDut(const toml::table& t, std::string_view src, const std::string& ctx, DutSpec* d) {
  Reader r(t, src, ctx);
  GYROCAL_RETURN_IF_ERROR(r.String("model", &d->model));
  GYROCAL_RETURN_IF_ERROR(r.String("preset", &d->preset));
  std::string axis = std::string(1, "xyz"[d->input_axis]);
  GYROCAL_RETURN_IF_ERROR(r.String("input_axis", &axis));
  if (axis != "x" && axis != "y" && axis != "z") {
    return InvalidArgumentError(fmt::format("{}: {}.input_axis must be x, y or z", src, ctx));
  }
  d->input_axis = axis[0] - 'x';
  std::int64_t seed = static_cast<std::int64_t>(d->seed);
  GYROCAL_RETURN_IF_ERROR(r.Integer("seed", &seed));
  d->seed = static_cast<std::uint64_t>(seed);
  GYROCAL_RETURN_IF_ERROR(r.Number("delay_s", &d->dynamics.delay_s));
  GYROCAL_RETURN_IF_ERROR(r.Number("bandwidth_hz", &d->dynamics.bandwidth_hz));
  GYROCAL_RETURN_IF_ERROR(r.Number("damping", &d->dynamics.damping));
  if (d->model != "gyro" && d->model != "imu") {
    return InvalidArgumentError(
        fmt::format("{}: {}.model '{}' must be gyro or imu", src, ctx, d->model));
  }
  return r.Finish();
}

// [station.reference]: the standard uncertainties its reference errors are drawn within.
Status ReadReference(const toml::table& t, std::string_view src, const std::string& ctx,
                     ReferenceUncertainties* u) {
  Reader r(t, src, ctx);
  GYROCAL_RETURN_IF_ERROR(r.Number("scale_relative", &u->scale_relative));
  GYROCAL_RETURN_IF_ERROR(r.Number("angle_arcsec", &u->angle_arcsec));
  GYROCAL_RETURN_IF_ERROR(r.Number("axis_arcsec", &u->axis_arcsec));
  GYROCAL_RETURN_IF_ERROR(r.Number("time_offset_s", &u->time_offset_s));
  GYROCAL_RETURN_IF_ERROR(r.Finish());
  return u->Validate().WithContext(Where(t, src));
}

Status ReadEncoder(const toml::table& t, std::string_view src, const std::string& ctx,
                   EncoderConfig* e) {
  Reader r(t, src, ctx);
  GYROCAL_RETURN_IF_ERROR(r.Bool("quadrature", &e->quadrature));
  GYROCAL_RETURN_IF_ERROR(r.Number("pitch_deg", &e->pitch_deg));
  GYROCAL_RETURN_IF_ERROR(r.Number("amplitude_v", &e->amplitude_v));
  GYROCAL_RETURN_IF_ERROR(r.Number("offset_x_v", &e->offset_x_v));
  GYROCAL_RETURN_IF_ERROR(r.Number("offset_y_v", &e->offset_y_v));
  GYROCAL_RETURN_IF_ERROR(r.Number("amplitude_ratio", &e->amplitude_ratio));
  GYROCAL_RETURN_IF_ERROR(r.Number("quadrature_error_deg", &e->quadrature_error_deg));
  GYROCAL_RETURN_IF_ERROR(r.Number("noise_v", &e->noise_v));
  GYROCAL_RETURN_IF_ERROR(r.Number("angle_resolution_deg", &e->angle_resolution_deg));
  return r.Finish();
}

}  // namespace

Result<LabConfig> ParseLabConfig(std::string_view text, std::string_view src) {
  GYROCAL_ASSIGN_OR_RETURN(toml::table root, io::ParseToml(text, src));
  LabConfig lab;
  Reader top(root, src, "lab file");
  Site site;
  int domain = 0;
  if (const toml::table* l = top.Table("lab")) {
    Reader r(*l, src, "lab");
    GYROCAL_RETURN_IF_ERROR(r.String("name", &lab.name));
    std::int64_t d = 0;
    GYROCAL_RETURN_IF_ERROR(r.Integer("dds_domain", &d));
    domain = static_cast<int>(d);
    GYROCAL_RETURN_IF_ERROR(r.Finish());
  }
  if (const toml::table* s = top.Table("site")) {
    Reader r(*s, src, "site");
    GYROCAL_RETURN_IF_ERROR(r.Number("latitude_deg", &site.latitude_deg));
    GYROCAL_RETURN_IF_ERROR(r.Number("height_m", &site.height_m));
    GYROCAL_RETURN_IF_ERROR(r.Number("heading_deg", &site.heading_deg));
    GYROCAL_RETURN_IF_ERROR(r.Number("gravity_mps2", &site.gravity_mps2));
    GYROCAL_RETURN_IF_ERROR(r.Finish());
    GYROCAL_RETURN_IF_ERROR(site.Validate().WithContext(Where(*s, src)));
  }
  const toml::array* stations = root.get_as<toml::array>("station");
  top.Table("station");  // marks the key as known
  GYROCAL_RETURN_IF_ERROR(top.Finish());
  if (!stations || stations->empty()) {
    return InvalidArgumentError(fmt::format("{}: no [[station]] entries", src));
  }
  std::set<std::string> ids;
  std::set<std::int64_t> ports;
  for (std::size_t i = 0; i < stations->size(); ++i) {
    const toml::table* t = (*stations)[i].as_table();
    if (!t) return InvalidArgumentError(fmt::format("{}: station {} is not a table", src, i + 1));
    StationSpec spec;
    const std::string ctx = fmt::format("station[{}]", i + 1);
    Reader r(*t, src, ctx);
    std::string id;
    GYROCAL_RETURN_IF_ERROR(r.String("id", &id));
    GYROCAL_RETURN_IF_ERROR(r.String("kind", &spec.kind));
    GYROCAL_RETURN_IF_ERROR(ApplyKind(spec.kind, &spec, Where(*t, src)));
    SimStationConfig& c = spec.config;
    c.id = id;
    c.site = site;
    c.dds_domain = domain;
    std::int64_t port = 0, block = static_cast<std::int64_t>(c.block_samples);
    GYROCAL_RETURN_IF_ERROR(r.Integer("port", &port));
    GYROCAL_RETURN_IF_ERROR(r.Number("sample_rate_hz", &c.sample_rate_hz));
    GYROCAL_RETURN_IF_ERROR(r.Integer("block_samples", &block));
    GYROCAL_RETURN_IF_ERROR(r.Number("physics_step_s", &c.table.physics_step_s));
    GYROCAL_RETURN_IF_ERROR(r.Number("settle_time_s", &c.table.table.settle_time_s));
    if (block < 1)
      return InvalidArgumentError(
          fmt::format("{}: {}.block_samples must be >= 1", Where(*t, src), ctx));
    c.block_samples = static_cast<std::size_t>(block);
    c.table.port = static_cast<int>(port);
    if (const toml::table* lim = r.Table("table")) {
      GYROCAL_RETURN_IF_ERROR(ReadLimits(*lim, src, ctx + ".table", &c.table.table.capabilities));
    }
    if (const toml::table* enc = r.Table("encoder")) {
      GYROCAL_RETURN_IF_ERROR(ReadEncoder(*enc, src, ctx + ".encoder", &c.encoder));
    }
    // The identity bit says what the stream carries: encoder.ux/uy exactly when the
    // station publishes quadrature (register map §2), whatever its kind.
    c.table.table.capabilities.has_quadrature_output = c.encoder.quadrature;
    if (const toml::table* dut = r.Table("dut")) {
      GYROCAL_RETURN_IF_ERROR(ReadDut(*dut, src, ctx + ".dut", &spec.dut));
    }
    if (const toml::table* ref = r.Table("reference")) {
      GYROCAL_RETURN_IF_ERROR(
          ReadReference(*ref, src, ctx + ".reference", &c.reference_uncertainties));
    }
    GYROCAL_RETURN_IF_ERROR(r.Finish());
    if (c.table.table.capabilities.serial.empty()) {
      c.table.table.capabilities.serial = "SIM-" + id;
    }
    if (!ids.insert(id).second) {
      return InvalidArgumentError(
          fmt::format("{}: station id '{}' is used twice", Where(*t, src), id));
    }
    if (port != 0 && !ports.insert(port).second) {
      return InvalidArgumentError(fmt::format("{}: port {} is used twice", Where(*t, src), port));
    }
    GYROCAL_RETURN_IF_ERROR(c.Validate().WithContext(Where(*t, src)));
    lab.stations.push_back(std::move(spec));
  }
  return lab;
}

Result<SimStationConfig> StationKindDefaults(std::string_view kind) {
  StationSpec spec;
  GYROCAL_RETURN_IF_ERROR(ApplyKind(std::string(kind), &spec, "StationKindDefaults"));
  return spec.config;
}

Result<LabConfig> LoadLabConfig(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFoundError(fmt::format("cannot read lab config {}", path));
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseLabConfig(ss.str(), path);
}

Result<std::unique_ptr<SimDut>> MakeDut(const StationSpec& spec, double sample_rate_hz,
                                        std::uint64_t lab_seed, std::size_t index) {
  const std::uint64_t seed = spec.dut.seed != 0 ? spec.dut.seed : DeriveSeed(lab_seed, index + 100);
  if (spec.dut.model == "imu") {
    ImuGrade grade;
    if (spec.dut.preset == "consumer-mems") {
      grade = ImuGrade::kConsumerMems;
    } else if (spec.dut.preset == "tactical") {
      grade = ImuGrade::kTactical;
    } else if (spec.dut.preset == "navigation") {
      grade = ImuGrade::kNavigation;
    } else {
      return InvalidArgumentError(
          fmt::format("station {}: imu grade '{}' (consumer-mems, tactical, navigation)",
                      spec.config.id, spec.dut.preset));
    }
    ImuErrorParams p = DrawImu(grade, seed);
    p.sample_rate_hz = sample_rate_hz;
    return MakeImuDut(p, spec.dut.dynamics, DeriveSeed(seed, 1));
  }
  GYROCAL_ASSIGN_OR_RETURN(GyroErrorParams p, GyroPreset(spec.dut.preset));
  p.sample_rate_hz = sample_rate_hz;
  return MakeSingleAxisGyroDut(p, spec.dut.dynamics, spec.dut.input_axis, seed);
}

}  // namespace gyrocal::sim
