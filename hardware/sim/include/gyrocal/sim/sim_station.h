// SimStation: one station of the simulated lab — a TableStation (Modbus TCP on loopback), the
// table kinematics, a mounted SimDut, the reference encoder, and a DDS sample publisher, all
// driven by the station's simulated clock.
//
// Sampling. Every 1/sample_rate_hz of simulated time (an integer number of physics steps)
// the station records one row: for each table axis k the reference "table.axis<k>.angle"
// [deg] (encoder angle: the table's actual angle, quantized to angle_resolution_deg) and
// "table.axis<k>.rate" [deg/s]; with a quadrature encoder "encoder.ux", "encoder.uy" [V];
// "table.mode" and "table.settled" [1]; then the DUT's channels. Rows are published in blocks
// of block_samples (docs/dds.md).
//
// Quadrature signals (docs/methods.md §8.1): Φ = 2π·θ/pitch,
//   u_x = a·cos Φ + p + n_x,   u_y = (a/r)·sin(Φ + α) + q + n_y,
// with white noise n of σ = noise_v.
//
// Thread-safety: public methods are safe from any thread.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "gyrocal/common/status.h"
#include "gyrocal/hardware/dds_samples.h"
#include "gyrocal/sim/dut.h"
#include "gyrocal/sim/kinematics.h"
#include "gyrocal/sim/noise.h"
#include "gyrocal/sim/table_station.h"

namespace gyrocal::sim {

struct EncoderConfig {
  bool quadrature = false;          // publish raw u_x, u_y
  double pitch_deg = 0.1;           // angle per signal period
  double amplitude_v = 1.0;         // a
  double offset_x_v = 0.05;         // p
  double offset_y_v = -0.03;        // q
  double amplitude_ratio = 1.08;    // r
  double quadrature_error_deg = 4;  // α
  double noise_v = 1e-3;            // σ of n_x, n_y
  double angle_resolution_deg = 0;  // quantization of the angle channel; 0: none
};

// The errors of a station's reference standard (docs/simulator.md "Reference errors"): what
// the DUT senses differs from what the station commands, reports and records by these.
//   scale           relative: the DUT senses (1 + scale) × every axis's angle, rate and
//                   acceleration — a rate table's rate scale error, a position table's angle
//                   scale, an exciter's amplitude error, a quadrature encoder's pitch error
//   angle_offset    per axis [deg]: added to the angle the DUT senses (a position table's
//                   zero error); empty: none
//   axis_tilt       per axis [rad], two components (about the two directions normal to the
//                   axis): the axis the DUT turns about is tilted from the nominal one
//                   (non-orthogonality, and the table base's level for the outermost axis);
//                   empty: none
//   time_offset_s   the reference's clock against the DUT's: the DUT senses the motion the
//                   station records time_offset_s earlier (appears that much later; with an
//                   exciter, a phase error of 360°·f·time_offset_s)
struct ReferenceErrors {
  double scale = 0;
  std::vector<double> angle_offset_deg;
  std::vector<std::array<double, 2>> axis_tilt_rad;
  double time_offset_s = 0;

  bool any() const;
  nlohmann::json ToJson() const;
};

// The standard uncertainties (k = 1) a station's reference is known to, as its certificate
// would state them; DrawReferenceErrors draws one station's errors within them.
struct ReferenceUncertainties {
  double scale_relative = 0;
  double angle_arcsec = 0;  // each axis's zero
  double axis_arcsec = 0;   // each tilt component
  double time_offset_s = 0;

  Status Validate() const;
  nlohmann::json ToJson() const;
};

// Errors drawn from N(0, u²) for each component, from `seed` (the same seed, the same
// errors), for a table of `axes` axes.
ReferenceErrors DrawReferenceErrors(const ReferenceUncertainties& u, std::size_t axes,
                                    std::uint64_t seed);

struct SimStationConfig {
  std::string id;                         // station id ([A-Za-z0-9_], docs/dds.md)
  TableStationOptions table;              // capabilities, port, speed, physics step
  std::vector<Vec3d> axes = {{0, 0, 1}};  // table axes, innermost first (kinematics.h)
  Mat3d mount = {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
  Site site;
  double sample_rate_hz = 1000;  // rows per simulated second (= the DUT's rate)
  std::size_t block_samples = 100;
  EncoderConfig encoder;
  std::uint64_t seed = 1;  // encoder noise stream (the DUT has its own seed)
  int dds_domain = 0;
  // The reference standard's true errors, and the uncertainties they were drawn within (both
  // stated in Truth() under "reference_errors"); zero: a perfect reference.
  ReferenceErrors reference_errors;
  ReferenceUncertainties reference_uncertainties;

  Status Validate() const;
  // reference_errors := DrawReferenceErrors(reference_uncertainties, axes, seed): the
  // station's reference errors follow from its seed.
  void DrawReferenceErrors();
};

class SimStation {
 public:
  static Result<std::unique_ptr<SimStation>> Start(SimStationConfig config,
                                                   std::unique_ptr<SimDut> dut);
  ~SimStation();

  const std::string& id() const { return config_.id; }
  int modbus_port() const { return table_->port(); }
  TableStation& table() { return *table_; }
  const std::vector<hardware::ChannelInfo>& channels() const { return channels_; }
  // Fault injection: the next n blocks are numbered but not sent.
  void DropBlocks(std::uint64_t n);
  std::uint64_t blocks_published();
  // Station description and the DUT's true parameters (`gyrocal sim --truth-dir`).
  nlohmann::json Truth() const;

 private:
  struct HistoryPoint {
    double t_s = 0;
    std::vector<AxisMotion> motion;
  };
  explicit SimStation(SimStationConfig config);
  void OnStep(const TableController& c);
  void Publish();
  Status AdminWrite(int addr, std::span<const std::uint16_t> values, TableController& tc);
  SensedInput InputAt(double t_s) const;
  std::vector<AxisMotion> MotionAt(double t_s) const;

  SimStationConfig config_;
  std::unique_ptr<SimDut> dut_;
  std::optional<TableKinematics> kinematics_;
  std::vector<hardware::ChannelInfo> channels_;
  std::unique_ptr<hardware::DdsSamplePublisher> publisher_;
  std::unique_ptr<TableStation> table_;
  // Physics thread only (under the station lock):
  std::deque<HistoryPoint> history_;
  std::size_t history_max_ = 0;
  std::int64_t steps_per_sample_ = 1, step_count_ = 0;
  std::vector<double> rows_;
  double block_t0_s_ = 0;
  std::optional<WhiteNoise> noise_x_, noise_y_;
  // Blocks ready to publish, handed from the locked step hook to the unlocked publisher.
  std::mutex ready_mu_;
  struct Ready {
    double t0_s;
    std::vector<double> rows;
  };
  std::deque<Ready> ready_;
  std::uint64_t published_ = 0;
  std::int64_t hold_until_us_ = 0;  // injected block delay, on config_.table.clock
};

}  // namespace gyrocal::sim
