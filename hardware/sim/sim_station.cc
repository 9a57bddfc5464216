#include "gyrocal/sim/sim_station.h"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>

#include "gyrocal/sim/random.h"

namespace gyrocal::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;

// Cubic Hermite on [0, h] from values and derivatives at both ends, at fraction u ∈ [0, 1].
double Hermite(double y0, double d0, double y1, double d1, double h, double u) {
  const double u2 = u * u, u3 = u2 * u;
  return (2 * u3 - 3 * u2 + 1) * y0 + (u3 - 2 * u2 + u) * h * d0 + (-2 * u3 + 3 * u2) * y1 +
         (u3 - u2) * h * d1;
}
constexpr double kArcsecRad = kPi / (180.0 * 3600.0);

// `a` turned by the small angles t[0], t[1] about two unit vectors normal to it.
Vec3d Tilted(const Vec3d& a, const std::array<double, 2>& t) {
  const double n = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  const Vec3d u = {a[0] / n, a[1] / n, a[2] / n};
  // e1: normal to u (from the coordinate axis least aligned with it), e2 = u × e1.
  const int k = std::abs(u[0]) <= std::abs(u[1]) && std::abs(u[0]) <= std::abs(u[2])
                    ? 0
                    : (std::abs(u[1]) <= std::abs(u[2]) ? 1 : 2);
  Vec3d c = {0, 0, 0};
  c[k] = 1;
  const double d = c[0] * u[0] + c[1] * u[1] + c[2] * u[2];
  Vec3d e1 = {c[0] - d * u[0], c[1] - d * u[1], c[2] - d * u[2]};
  const double m = std::sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
  for (double& x : e1) x /= m;
  const Vec3d e2 = {u[1] * e1[2] - u[2] * e1[1], u[2] * e1[0] - u[0] * e1[2],
                    u[0] * e1[1] - u[1] * e1[0]};
  Vec3d r;
  for (int i = 0; i < 3; ++i) r[i] = u[i] + t[0] * e1[i] + t[1] * e2[i];
  const double rn = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  for (double& x : r) x /= rn;
  return r;
}
}  // namespace

bool ReferenceErrors::any() const {
  const auto nonzero = [](double x) { return x != 0; };
  return scale != 0 || time_offset_s != 0 || std::ranges::any_of(angle_offset_deg, nonzero) ||
         std::ranges::any_of(axis_tilt_rad, [&](const std::array<double, 2>& t) {
           return nonzero(t[0]) || nonzero(t[1]);
         });
}

nlohmann::json ReferenceErrors::ToJson() const {
  nlohmann::json tilt = nlohmann::json::array();
  for (const auto& t : axis_tilt_rad) tilt.push_back({t[0], t[1]});
  return {{"scale", scale},
          {"angle_offset_deg", angle_offset_deg},
          {"axis_tilt_rad", tilt},
          {"time_offset_s", time_offset_s}};
}

Status ReferenceUncertainties::Validate() const {
  for (auto [v, name] : {std::pair{scale_relative, "scale_relative"},
                         {angle_arcsec, "angle_arcsec"},
                         {axis_arcsec, "axis_arcsec"},
                         {time_offset_s, "time_offset_s"}}) {
    if (!(v >= 0) || !std::isfinite(v)) {
      return InvalidArgumentError(
          fmt::format("reference uncertainty {} must be >= 0 and finite, got {}", name, v));
    }
  }
  return Status();
}

nlohmann::json ReferenceUncertainties::ToJson() const {
  return {{"scale_relative", scale_relative},
          {"angle_arcsec", angle_arcsec},
          {"axis_arcsec", axis_arcsec},
          {"time_offset_s", time_offset_s}};
}

ReferenceErrors DrawReferenceErrors(const ReferenceUncertainties& u, std::size_t axes,
                                    std::uint64_t seed) {
  // One stream per component, so that a new component never changes the others' draws.
  ReferenceErrors e;
  e.scale = u.scale_relative * Rng(DeriveSeed(seed, 0)).Gaussian();
  e.time_offset_s = u.time_offset_s * Rng(DeriveSeed(seed, 1)).Gaussian();
  if (u.angle_arcsec > 0) {
    Rng r(DeriveSeed(seed, 2));
    for (std::size_t a = 0; a < axes; ++a) {
      e.angle_offset_deg.push_back(u.angle_arcsec / 3600.0 * r.Gaussian());
    }
  }
  if (u.axis_arcsec > 0) {
    Rng r(DeriveSeed(seed, 3));
    for (std::size_t a = 0; a < axes; ++a) {
      const double t0 = r.Gaussian(), t1 = r.Gaussian();
      e.axis_tilt_rad.push_back({u.axis_arcsec * kArcsecRad * t0, u.axis_arcsec * kArcsecRad * t1});
    }
  }
  return e;
}

Status SimStationConfig::Validate() const {
  GYROCAL_RETURN_IF_ERROR(hardware::SampleTopicName(id).status());
  GYROCAL_RETURN_IF_ERROR(table.Validate());
  if (axes.size() != table.table.capabilities.axes.size()) {
    return InvalidArgumentError(fmt::format("station {}: {} kinematic axes for a {}-axis table", id,
                                            axes.size(), table.table.capabilities.axes.size()));
  }
  if (!(sample_rate_hz > 0) || block_samples == 0) {
    return InvalidArgumentError(
        fmt::format("station {}: need sample_rate_hz > 0 and block_samples >= 1", id));
  }
  const double steps = 1.0 / (sample_rate_hz * table.physics_step_s);
  if (std::abs(steps - std::round(steps)) > 1e-9 * steps || std::round(steps) < 1) {
    return InvalidArgumentError(fmt::format(
        "station {}: the sample period 1/{} Hz must be a whole number of physics steps of {} s", id,
        sample_rate_hz, table.physics_step_s));
  }
  if (encoder.quadrature && !(encoder.pitch_deg > 0)) {
    return InvalidArgumentError(fmt::format("station {}: encoder pitch must be > 0", id));
  }
  GYROCAL_RETURN_IF_ERROR(reference_uncertainties.Validate().WithContext("station " + id));
  const ReferenceErrors& e = reference_errors;
  if (!(std::abs(e.scale) < 0.1) || !std::isfinite(e.time_offset_s) ||
      (!e.angle_offset_deg.empty() && e.angle_offset_deg.size() != axes.size()) ||
      (!e.axis_tilt_rad.empty() && e.axis_tilt_rad.size() != axes.size())) {
    return InvalidArgumentError(fmt::format(
        "station {}: reference errors need |scale| < 0.1, a finite time offset and one angle "
        "offset and tilt per axis (or none)",
        id));
  }
  return Status();
}

void SimStationConfig::DrawReferenceErrors() {
  // Stream 7 of the station seed: apart from the encoder noise's streams 0 and 1.
  reference_errors =
      sim::DrawReferenceErrors(reference_uncertainties, axes.size(), DeriveSeed(seed, 7));
}

SimStation::SimStation(SimStationConfig config) : config_(std::move(config)) {}

Result<std::unique_ptr<SimStation>> SimStation::Start(SimStationConfig config,
                                                      std::unique_ptr<SimDut> dut) {
  GYROCAL_RETURN_IF_ERROR(config.Validate());
  if (!dut) return InvalidArgumentError("station " + config.id + ": no DUT");
  if (std::abs(dut->sample_rate_hz() - config.sample_rate_hz) > 1e-9 * config.sample_rate_hz) {
    return InvalidArgumentError(fmt::format(
        "station {}: the DUT samples at {} Hz but the station at {} Hz (they share one time base)",
        config.id, dut->sample_rate_hz(), config.sample_rate_hz));
  }
  std::unique_ptr<SimStation> st(new SimStation(std::move(config)));
  SimStationConfig& c = st->config_;
  // The DUT turns about the true axes: the nominal ones tilted by the reference's errors.
  std::vector<Vec3d> true_axes = c.axes;
  for (std::size_t a = 0; a < c.reference_errors.axis_tilt_rad.size(); ++a) {
    true_axes[a] = Tilted(true_axes[a], c.reference_errors.axis_tilt_rad[a]);
  }
  GYROCAL_ASSIGN_OR_RETURN(TableKinematics k,
                           TableKinematics::Create(std::move(true_axes), c.mount, c.site));
  st->kinematics_ = std::move(k);
  st->dut_ = std::move(dut);
  const int n_axes = static_cast<int>(c.axes.size());
  for (int a = 0; a < n_axes; ++a) {
    st->channels_.push_back({fmt::format("table.axis{}.angle", a), "deg"});
    st->channels_.push_back({fmt::format("table.axis{}.rate", a), "deg/s"});
  }
  if (c.encoder.quadrature) {
    st->channels_.push_back({"encoder.ux", "V"});
    st->channels_.push_back({"encoder.uy", "V"});
    st->noise_x_.emplace(c.encoder.noise_v, DeriveSeed(c.seed, 0));
    st->noise_y_.emplace(c.encoder.noise_v, DeriveSeed(c.seed, 1));
  }
  st->channels_.push_back({"table.mode", "1"});
  st->channels_.push_back({"table.settled", "1"});
  for (const hardware::ChannelInfo& ch : st->dut_->channels()) st->channels_.push_back(ch);
  GYROCAL_ASSIGN_OR_RETURN(st->publisher_,
                           hardware::DdsSamplePublisher::Create(c.id, st->channels_, c.dds_domain));
  st->steps_per_sample_ = std::llround(1.0 / (c.sample_rate_hz * c.table.physics_step_s));
  // History long enough for the DUT's delay plus margin (the delay is in its truth).
  const double delay = st->dut_->Truth().value("/dynamics/delay_s"_json_pointer, 0.0);
  const double lag = delay + c.reference_errors.time_offset_s;
  if (lag < 0) {
    return InvalidArgumentError(fmt::format(
        "station {}: a reference time offset of {} s would have the DUT sense the future (its "
        "delay is {} s)",
        c.id, c.reference_errors.time_offset_s, delay));
  }
  st->history_max_ = static_cast<std::size_t>(std::ceil(lag / c.table.physics_step_s)) + 4;
  SimStation* self = st.get();
  c.table.on_step = [self](const TableController& tc) { self->OnStep(tc); };
  c.table.after_steps = [self] { self->Publish(); };
  c.table.admin_write = [self](int addr, std::span<const std::uint16_t> v, TableController& tc) {
    return self->AdminWrite(addr, v, tc);
  };
  GYROCAL_ASSIGN_OR_RETURN(st->table_, TableStation::Start(c.table));
  return st;
}

SimStation::~SimStation() {
  table_.reset();  // stops the physics thread before the hooks' state goes
}

std::vector<AxisMotion> SimStation::MotionAt(double t_s) const {
  GYROCAL_CHECK(!history_.empty(), "no history yet");
  if (t_s <= history_.front().t_s) return history_.front().motion;
  if (t_s >= history_.back().t_s) return history_.back().motion;
  // Uniform steps: index arithmetic, then Hermite between the neighbours.
  const double h = config_.table.physics_step_s;
  auto i = static_cast<std::size_t>((t_s - history_.front().t_s) / h);
  i = std::min(i, history_.size() - 2);
  const HistoryPoint& a = history_[i];
  const HistoryPoint& b = history_[i + 1];
  const double u = std::clamp((t_s - a.t_s) / (b.t_s - a.t_s), 0.0, 1.0);
  std::vector<AxisMotion> m(a.motion.size());
  for (std::size_t k = 0; k < m.size(); ++k) {
    const AxisMotion& p = a.motion[k];
    const AxisMotion& q = b.motion[k];
    m[k].angle_deg = Hermite(p.angle_deg, p.rate_dps, q.angle_deg, q.rate_dps, b.t_s - a.t_s, u);
    m[k].rate_dps = Hermite(p.rate_dps, p.accel_dps2, q.rate_dps, q.accel_dps2, b.t_s - a.t_s, u);
    m[k].accel_dps2 = p.accel_dps2 + u * (q.accel_dps2 - p.accel_dps2);
  }
  return m;
}

SensedInput SimStation::InputAt(double t_s) const {
  const ReferenceErrors& e = config_.reference_errors;
  std::vector<AxisMotion> m = MotionAt(t_s - e.time_offset_s);
  if (e.scale != 0 || !e.angle_offset_deg.empty()) {
    for (std::size_t k = 0; k < m.size(); ++k) {
      m[k].angle_deg *= 1 + e.scale;
      m[k].rate_dps *= 1 + e.scale;
      m[k].accel_dps2 *= 1 + e.scale;
      if (!e.angle_offset_deg.empty()) m[k].angle_deg += e.angle_offset_deg[k];
    }
  }
  return kinematics_->Sense(m);
}

void SimStation::OnStep(const TableController& c) {
  HistoryPoint hp;
  hp.t_s = c.time_s();
  const int n_axes = static_cast<int>(config_.axes.size());
  for (int a = 0; a < n_axes; ++a) {
    const AxisState& s = c.axis(a);
    hp.motion.push_back({s.angle_deg, s.rate_dps, s.accel_dps2});
  }
  history_.push_back(std::move(hp));
  while (history_.size() > history_max_) history_.pop_front();
  if (++step_count_ % steps_per_sample_ != 0) return;

  const double t = c.time_s();
  const HistoryPoint& now = history_.back();
  if (rows_.empty()) block_t0_s_ = t;
  for (int a = 0; a < n_axes; ++a) {
    double angle = now.motion[static_cast<std::size_t>(a)].angle_deg;
    const double res = config_.encoder.angle_resolution_deg;
    if (res > 0) angle = res * std::round(angle / res);
    rows_.push_back(angle);
    rows_.push_back(now.motion[static_cast<std::size_t>(a)].rate_dps);
  }
  if (config_.encoder.quadrature) {
    const EncoderConfig& e = config_.encoder;
    const double phi = 2 * kPi * now.motion[0].angle_deg / e.pitch_deg;
    const double alpha = e.quadrature_error_deg * kPi / 180;
    rows_.push_back(e.amplitude_v * std::cos(phi) + e.offset_x_v + noise_x_->Next());
    rows_.push_back(e.amplitude_v / e.amplitude_ratio * std::sin(phi + alpha) + e.offset_y_v +
                    noise_y_->Next());
  }
  const hardware::TableStatus st = c.GetStatus();
  rows_.push_back(static_cast<double>(st.mode));
  rows_.push_back(st.all_settled() ? 1.0 : 0.0);
  const std::size_t off = rows_.size();
  rows_.resize(off + dut_->channels().size());
  dut_->Sample(
      t, [this](double tq) { return InputAt(tq); },
      std::span(rows_).subspan(off, dut_->channels().size()));
  if (rows_.size() == config_.block_samples * channels_.size()) {
    std::lock_guard lock(ready_mu_);
    ready_.push_back({block_t0_s_, std::move(rows_)});
    rows_.clear();
  }
}

Status SimStation::AdminWrite(int addr, std::span<const std::uint16_t> v, TableController& tc) {
  // Value of the register at `a` within this write, if the write covers it.
  auto at = [&](int a) -> std::optional<std::uint16_t> {
    if (a < addr || a >= addr + static_cast<int>(v.size())) return std::nullopt;
    return v[static_cast<std::size_t>(a - addr)];
  };
  if (auto x = at(kAdminBase + 0); x && *x != 0) table_->DropConnections();
  if (auto x = at(kAdminBase + 1)) table_->SetStalled(*x != 0);
  if (auto x = at(kAdminBase + 2)) table_->SetExceptionCode(*x);
  if (auto x = at(kAdminBase + 3); x && *x != 0) {
    if (*x > static_cast<std::uint16_t>(hardware::FaultCode::kInternal)) {
      return InvalidArgumentError(fmt::format("admin: no fault code {}", *x));
    }
    tc.InjectFault(static_cast<hardware::FaultCode>(*x),
                   "injected through the simulator admin block");
  }
  auto hi4 = at(kAdminBase + 4), lo4 = at(kAdminBase + 5);
  if (hi4 && lo4) DropBlocks((std::uint64_t{*hi4} << 16) | *lo4);
  auto hi6 = at(kAdminBase + 6), lo6 = at(kAdminBase + 7);
  if (hi6 && lo6) {
    const float delay = std::bit_cast<float>((std::uint32_t{*hi6} << 16) | *lo6);
    if (!(delay >= 0) || delay > 3600) {
      return InvalidArgumentError(fmt::format("admin: block delay {} s", delay));
    }
    std::lock_guard lock(ready_mu_);
    hold_until_us_ = config_.table.clock->SteadyNowUs() + std::llround(1e6 * delay);
  }
  return Status();
}

void SimStation::Publish() {
  std::deque<Ready> batch;
  {
    std::lock_guard lock(ready_mu_);
    // Injected delay: the queue grows.
    if (config_.table.clock->SteadyNowUs() < hold_until_us_) return;
    batch.swap(ready_);
  }
  for (Ready& r : batch) {
    const Status s = publisher_->Publish(r.t0_s, 1.0 / config_.sample_rate_hz, r.rows);
    GYROCAL_CHECK(s.ok(), s.message().c_str());  // only a ragged block can fail, a bug here
    std::lock_guard lock(ready_mu_);
    ++published_;
  }
}

void SimStation::DropBlocks(std::uint64_t n) { publisher_->DropNext(n); }

std::uint64_t SimStation::blocks_published() {
  std::lock_guard lock(ready_mu_);
  return published_;
}

nlohmann::json SimStation::Truth() const {
  const hardware::Capabilities& caps = config_.table.table.capabilities;
  nlohmann::json axes = nlohmann::json::array();
  for (const Vec3d& a : config_.axes) axes.push_back(a);
  nlohmann::json enc = {{"quadrature", config_.encoder.quadrature},
                        {"angle_resolution_deg", config_.encoder.angle_resolution_deg}};
  if (config_.encoder.quadrature) {
    const EncoderConfig& e = config_.encoder;
    enc.update({{"pitch_deg", e.pitch_deg},
                {"amplitude_v", e.amplitude_v},
                {"offset_x_v", e.offset_x_v},
                {"offset_y_v", e.offset_y_v},
                {"amplitude_ratio", e.amplitude_ratio},
                {"quadrature_error_deg", e.quadrature_error_deg},
                {"noise_v", e.noise_v}});
  }
  return {{"station", config_.id},
          {"model", caps.model},
          {"modbus_port", table_ ? table_->port() : 0},
          {"sample_rate_hz", config_.sample_rate_hz},
          {"site",
           {{"latitude_deg", config_.site.latitude_deg},
            {"height_m", config_.site.height_m},
            {"heading_deg", config_.site.heading_deg},
            {"gravity_mps2", kinematics_->gravity_mps2()}}},
          {"axes", axes},
          {"mount", nlohmann::json::array({config_.mount[0], config_.mount[1], config_.mount[2]})},
          {"encoder", enc},
          {"reference_errors",
           {{"errors", config_.reference_errors.ToJson()},
            {"standard_uncertainties", config_.reference_uncertainties.ToJson()}}},
          {"dut", dut_->Truth()}};
}

}  // namespace gyrocal::sim
