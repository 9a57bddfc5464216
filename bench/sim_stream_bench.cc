// How fast can the simulated lab run? A 3-axis position table with a 2 kHz IMU (14 channels:
// 3 axes × angle/rate, mode, settled, 6 IMU outputs) streams to a DdsAcquisition subscriber
// in the same process while the table turns; for each --speed the run passes when every
// block arrives (no DATA_LOSS, no stall) and simulated time keeps pace (no slip). Then the
// Modbus command round trip (ReadStatus and HoldRate) on loopback.
//
// Usage: sim_stream_bench [wall_seconds_per_speed]     (CYCLONEDDS_URI must pin loopback)
// Results: docs/performance.md.
#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "gyrocal/hardware/dds_samples.h"
#include "gyrocal/hardware/modbus_turntable.h"
#include "gyrocal/hardware/testing/turntables.h"
#include "gyrocal/sim/imu_model.h"
#include "gyrocal/sim/sim_station.h"

using namespace gyrocal;
using namespace std::chrono_literals;

namespace {

sim::SimStationConfig Config(const std::string& id, double speed) {
  sim::SimStationConfig c;
  c.id = id;
  hardware::Capabilities& caps = c.table.table.capabilities;
  caps.model = "three-axis position/rate table";
  caps.mode_support = hardware::kSupportsPosition | hardware::kSupportsRate;
  caps.axes.assign(3, hardware::testing::RateAxis(300, 200));
  c.axes = {{0, 0, 1}, {1, 0, 0}, {0, 0, 1}};
  c.table.speed = speed;
  c.table.physics_step_s = 5e-4;  // 2 kHz: one step per sample
  c.sample_rate_hz = 2000;
  c.block_samples = 200;  // 100 ms of data per block
  return c;
}

struct Run {
  double speed = 0;
  std::uint64_t blocks = 0, losses = 0, slips = 0;
  double sim_s = 0, wall_s = 0;
  bool stalled = false;
};

Run RunAt(double speed, double wall_s, int index) {
  const std::string id = "bench_" + std::to_string(::getpid()) + "_" + std::to_string(index);
  Run r;
  r.speed = speed;
  auto sub = hardware::DdsAcquisition::Create(id);
  if (!sub.ok()) std::abort();
  sim::ImuErrorParams p = sim::DrawImu(sim::ImuGrade::kTactical, 7);
  p.sample_rate_hz = 2000;
  auto dut = sim::MakeImuDut(p, {}, 1);
  auto st = sim::SimStation::Start(Config(id, speed), *std::move(dut));
  if (!st.ok()) {
    std::fprintf(stderr, "%s\n", st.status().ToString().c_str());
    std::exit(1);
  }
  hardware::ModbusTurntableOptions mo;
  mo.port = (*st)->modbus_port();
  auto table = hardware::ModbusTurntable::Connect(mo);
  if (!table.ok() || !(*table)->HoldRate({0, 50, 0}).ok()) std::abort();
  const auto start = std::chrono::steady_clock::now();
  double first_t = -1, last_t = 0;
  while (std::chrono::steady_clock::now() - start < std::chrono::duration<double>(wall_s)) {
    Result<hardware::SampleBlock> b = (*sub)->Next(2s);
    if (!b.ok()) {
      if (b.status().code() == StatusCode::kDataLoss) ++r.losses;
      if (b.status().code() == StatusCode::kDeadlineExceeded) r.stalled = true;
      continue;
    }
    if (first_t < 0) first_t = b->t0_s;
    last_t = b->t_end_s();
    ++r.blocks;
  }
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.sim_s = last_t - first_t;
  r.slips = (*st)->table().slips();
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  const double wall = argc > 1 ? std::atof(argv[1]) : 3.0;
  std::printf("2 kHz 3-axis IMU station, 14 channels, 200-sample blocks, %.1f s per speed\n", wall);
  std::printf("%8s %10s %10s %8s %8s %8s %s\n", "speed", "sim s", "blocks", "lost", "slips", "pace",
              "verdict");
  double best = 0;
  int i = 0;
  for (double speed : {10.0, 50.0, 100.0, 200.0, 400.0, 600.0, 800.0, 1200.0, 1600.0, 2400.0}) {
    const Run r = RunAt(speed, wall, i++);
    const double pace = r.sim_s / (r.wall_s * speed);  // 1 = simulated time kept up
    const bool ok = r.losses == 0 && r.slips == 0 && !r.stalled && pace > 0.9;
    std::printf("%8.0f %10.2f %10llu %8llu %8llu %8.3f %s\n", speed, r.sim_s,
                static_cast<unsigned long long>(r.blocks),
                static_cast<unsigned long long>(r.losses), static_cast<unsigned long long>(r.slips),
                pace, ok ? "ok" : "FAIL");
    if (ok) best = speed;
    if (!ok) break;
  }
  std::printf("highest speed without loss: %.0fx real time\n", best);

  // Modbus round trips on loopback (the station idle at speed 1).
  auto st = sim::SimStation::Start(Config("bench_rtt_" + std::to_string(::getpid()), 1),
                                   *sim::MakeImuDut(
                                       [] {
                                         sim::ImuErrorParams p;
                                         p.sample_rate_hz = 2000;
                                         return p;
                                       }(),
                                       {}, 1));
  hardware::ModbusTurntableOptions mo;
  mo.port = (*st)->modbus_port();
  auto table = hardware::ModbusTurntable::Connect(mo);
  std::vector<double> read_us, cmd_us;
  for (int k = 0; k < 2000; ++k) {
    auto t0 = std::chrono::steady_clock::now();
    if (!(*table)->ReadStatus().ok()) std::abort();
    auto t1 = std::chrono::steady_clock::now();
    if (!(*table)->HoldRate({0, (k % 2) ? 10.0 : -10.0, 0}).ok()) std::abort();
    auto t2 = std::chrono::steady_clock::now();
    read_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    cmd_us.push_back(std::chrono::duration<double, std::micro>(t2 - t1).count());
  }
  auto pct = [](std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
  };
  std::printf("modbus ReadStatus (88 registers): median %.0f us, p99 %.0f us\n", pct(read_us, 0.5),
              pct(read_us, 0.99));
  std::printf("modbus HoldRate (15-register write): median %.0f us, p99 %.0f us\n",
              pct(cmd_us, 0.5), pct(cmd_us, 0.99));
  return 0;
}
