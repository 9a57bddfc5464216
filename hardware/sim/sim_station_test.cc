// A whole simulated station over real loopback: Modbus commands in, DDS sample blocks out.
#include "gyrocal/sim/sim_station.h"

#include <gtest/gtest.h>
#include <modbus.h>

#include <bit>
#include <cerrno>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "gyrocal/hardware/modbus_turntable.h"
#include "gyrocal/hardware/testing/turntables.h"
#include "gyrocal/sim/presets.h"

namespace gyrocal::sim {
namespace {

using namespace std::chrono_literals;

constexpr double kPi = 3.14159265358979323846;

SimStationConfig RateTableConfig(const std::string& id) {
  SimStationConfig c;
  c.id = id;
  hardware::Capabilities& caps = c.table.table.capabilities;
  caps = hardware::testing::RateTable(1000, 500);
  caps.vendor = "gyrocal-sim";
  caps.model = "single-axis rate table";
  c.table.speed = 50;
  c.table.physics_step_s = 1e-3;
  c.sample_rate_hz = 1000;
  c.block_samples = 100;
  c.site.latitude_deg = 45;
  return c;
}

std::unique_ptr<SimDut> NoiselessFog() {
  Result<GyroErrorParams> p = GyroPreset("fog-analog");
  EXPECT_TRUE(p.ok());
  GyroErrorParams q = *p;
  q.sample_rate_hz = 1000;
  q.arw_deg_per_sqrt_h = q.bias_instability_deg_per_h = q.rrw_deg_per_h_per_sqrt_h = 0;
  q.rate_ramp_deg_per_h2 = 0;
  q.angle_quantum_deg = q.output_lsb = 0;
  Result<std::unique_ptr<SimDut>> d = MakeSingleAxisGyroDut(q, {}, /*input_axis=*/2, 7);
  EXPECT_TRUE(d.ok()) << d.status();
  return d.ok() ? *std::move(d) : nullptr;
}

std::string Id(const char* s) { return std::string(s) + "_" + std::to_string(::getpid()); }

TEST(SimStationTest, RateStepOverModbusArrivesOverDdsWithWholeRevolutions) {
  const std::string id = Id("rt");
  auto sub = hardware::DdsAcquisition::Create(id);
  ASSERT_TRUE(sub.ok()) << sub.status();
  auto st = SimStation::Start(RateTableConfig(id), NoiselessFog());
  ASSERT_TRUE(st.ok()) << st.status();
  hardware::ModbusTurntableOptions mo;
  mo.port = (*st)->modbus_port();
  auto table = hardware::ModbusTurntable::Connect(mo);
  ASSERT_TRUE(table.ok()) << table.status();
  ASSERT_TRUE((*table)->HoldRate({0, 90, 500}).ok());
  // When the command took effect, on the station's clock: samples up to then show the table
  // at rest, settled there (blocks published before the command may still be queued).
  Result<hardware::TableStatus> acked = (*table)->ReadStatus();
  ASSERT_TRUE(acked.ok()) << acked.status();
  const double t_command = acked->command_started_s();

  // Collect from the first settled sample after the command, then exactly 4 s of simulated
  // time = one revolution at 90 deg/s.
  std::vector<double> out, angle;
  double t_start = -1;
  std::size_t c_out = 0, c_settled = 0, c_angle = 0;
  while (true) {
    Result<hardware::SampleBlock> b = (*sub)->Next(5s);
    ASSERT_TRUE(b.ok()) << b.status();
    c_out = *b->FindChannel("dut.out");
    c_settled = *b->FindChannel("table.settled");
    c_angle = *b->FindChannel("table.axis0.angle");
    EXPECT_EQ(b->channels[c_out].unit, "mV");
    for (std::size_t i = 0; i < b->n_samples; ++i) {
      const double t = b->t0_s + static_cast<double>(i) * b->dt_s;
      if (t_start < 0 && t > t_command + 0.5 * b->dt_s && b->column(c_settled)[i] == 1) {
        t_start = t;
      }
      if (t_start >= 0 && out.size() < 4000) {
        out.push_back(b->column(c_out)[i]);
        angle.push_back(b->column(c_angle)[i]);
      }
    }
    if (out.size() == 4000) break;
  }
  EXPECT_EQ((*sub)->checker().losses(), 0u);
  // 4000 samples at 1 kHz = 4 s; 90 deg/s → 360 deg (the last sample is one step short).
  EXPECT_NEAR(angle.back() - angle.front(), 360 - 90 * 1e-3, 1e-3);
  double mean = 0;
  for (double v : out) mean += v;
  mean /= static_cast<double>(out.size());
  // Over whole revolutions the gyro sees 90 deg/s plus the vertical Earth rate Ω·sin 45°.
  const double omega_up_dps = 7.292115e-5 * 180 / kPi * std::sin(kPi / 4);
  Result<GyroErrorParams> p = GyroPreset("fog-analog");
  ASSERT_TRUE(p.ok());
  GyroErrorParams q = *p;
  q.sample_rate_hz = 1000;
  auto ref = GyroModel::Create(q, 1);
  ASSERT_TRUE(ref.ok());
  const double expect = (*ref)->MeanOutput(90 + omega_up_dps);
  // Noiseless DUT: the residual is the servo's cogging ripple averaged over one revolution
  // (24 cycles, whole: cancels to the integration rounding) — bound it by 1e-6 relative.
  EXPECT_NEAR(mean, expect, 1e-6 * std::abs(expect));
}

// The station's timing (docs/simulator.md "DUT dynamics"): the DUT's sample and the table's
// channels of one row are stamped with the same instant, so on a constant-acceleration ramp
// the DUT's rate lags the row's own table rate by exactly the group delay the truth states.
// An ideal table (no cogging) follows its reference exactly; the DUT has no errors or noise,
// and its 0.5 ms delay is half a physics step (interpolated, exact on a ramp).
TEST(SimStationTest, DutLagsTheTableChannelsByTheStatedGroupDelay) {
  const std::string id = Id("lag");
  auto sub = hardware::DdsAcquisition::Create(id);
  ASSERT_TRUE(sub.ok()) << sub.status();
  SimStationConfig c = RateTableConfig(id);
  c.table.table.cogging_accel_dps2 = 0;
  // 5× real time: the reader takes every row of the ramp from the stream, and at 50× a loaded
  // machine (the suite on two cores) fell behind the reader's 256 blocks (0.5 s at 50×).
  c.table.speed = 5;
  GyroErrorParams g;  // K = 1, no errors, no noise
  g.sample_rate_hz = c.sample_rate_hz;
  const DutDynamics dyn{.delay_s = 5e-4, .bandwidth_hz = 120, .damping = 0.6};
  Result<std::unique_ptr<SimDut>> dut = MakeSingleAxisGyroDut(g, dyn, 2, 3);
  ASSERT_TRUE(dut.ok()) << dut.status();
  auto st = SimStation::Start(c, *std::move(dut));
  ASSERT_TRUE(st.ok()) << st.status();
  const double tau = (*st)->Truth()["dut"]["dynamics"]["group_delay_s"].get<double>();
  EXPECT_EQ(tau, dyn.GroupDelay(c.sample_rate_hz));
  hardware::ModbusTurntableOptions mo;
  mo.port = (*st)->modbus_port();
  auto table = hardware::ModbusTurntable::Connect(mo);
  ASSERT_TRUE(table.ok()) << table.status();
  constexpr double kAccel = 500, kRate = 400;
  // The reader's first blocks arrive once DDS discovery is done, which on a loaded machine
  // can be after a ramp commanded at once has begun: take the at-rest reading first.
  double at_rest = NAN;
  {
    Result<hardware::SampleBlock> b = (*sub)->Next(5s);
    ASSERT_TRUE(b.ok()) << b.status();
    const std::size_t c_out = *b->FindChannel("dut.out");
    const std::size_t c_rate = *b->FindChannel("table.axis0.rate");
    for (std::size_t i = 0; i < b->n_samples; ++i) {
      if (b->column(c_rate)[i] == 0) at_rest = b->column(c_out)[i];
    }
  }
  ASSERT_TRUE((*table)->HoldRate({0, kRate, kAccel}).ok());
  // At rest the DUT reads the vertical Earth rate, in steady state; on the ramp it reads
  // that plus the table rate τ earlier. Rows from 0.2 s into the ramp (the DUT's start-up
  // transient, pole radius ≈ 0.64 per sample, is gone) to 0.1 s before its end.
  double worst = 0;
  std::size_t on_ramp = 0;
  bool ramp_over = false;
  while (!ramp_over) {
    Result<hardware::SampleBlock> b = (*sub)->Next(5s);
    ASSERT_TRUE(b.ok()) << b.status();
    const std::size_t c_out = *b->FindChannel("dut.out");
    const std::size_t c_rate = *b->FindChannel("table.axis0.rate");
    for (std::size_t i = 0; i < b->n_samples; ++i) {
      const double rate = b->column(c_rate)[i], out = b->column(c_out)[i];
      if (rate == 0 && on_ramp == 0) at_rest = out;
      if (rate >= kRate) ramp_over = true;
      if (rate < 0.2 * kAccel || rate > kRate - 0.1 * kAccel) continue;
      ++on_ramp;
      worst = std::max(worst, std::abs((rate - (out - at_rest)) / kAccel - tau));
    }
  }
  ASSERT_FALSE(std::isnan(at_rest));
  EXPECT_GT(on_ramp, 400u);
  // Rounding: rates up to 400 deg/s carry ~6e-14 deg/s per ulp, the biquad amplifies its
  // rounding less than tenfold, over 500 deg/s² that is ~1e-15 s; 1e-12 s bounds it with
  // margin and is 1e-4 of 1 % of the ~1 µs a delay measurement resolves.
  EXPECT_LT(worst, 1e-12) << "stated group delay " << tau << " s";
  std::printf("on-ramp lag vs the stated group delay %.9g s: at most %.2g s off (%zu rows)\n", tau,
              worst, on_ramp);
}

TEST(SimStationTest, DroppedBlocksAreDetectedDownstream) {
  const std::string id = Id("drop");
  auto sub = hardware::DdsAcquisition::Create(id);
  ASSERT_TRUE(sub.ok()) << sub.status();
  auto st = SimStation::Start(RateTableConfig(id), NoiselessFog());
  ASSERT_TRUE(st.ok()) << st.status();
  ASSERT_TRUE((*sub)->Next(5s).ok());
  (*st)->DropBlocks(3);
  bool lost = false;
  for (int i = 0; i < 50 && !lost; ++i) {
    Result<hardware::SampleBlock> b = (*sub)->Next(5s);
    if (!b.ok()) {
      EXPECT_EQ(b.status().code(), StatusCode::kDataLoss) << b.status();
      EXPECT_NE(b.status().message().find("3 sample block(s) lost"), std::string::npos)
          << b.status();
      lost = true;
    }
  }
  EXPECT_TRUE(lost);
  EXPECT_TRUE((*sub)->Next(5s).ok());  // the stream continues
}

// The admin block (holding 900–909) injects faults from any Modbus client.
TEST(SimStationTest, AdminRegistersInjectFaults) {
  const std::string id = Id("admin");
  auto sub = hardware::DdsAcquisition::Create(id);
  ASSERT_TRUE(sub.ok()) << sub.status();
  auto st = SimStation::Start(RateTableConfig(id), NoiselessFog());
  ASSERT_TRUE(st.ok()) << st.status();
  modbus_t* ctx = modbus_new_tcp("127.0.0.1", (*st)->modbus_port());
  ASSERT_EQ(modbus_connect(ctx), 0);
  std::uint16_t st_regs[2];
  // 902: answer everything else with exception 06 (device busy) until cleared.
  ASSERT_EQ(modbus_write_register(ctx, kAdminBase + 2, MODBUS_EXCEPTION_SLAVE_OR_SERVER_BUSY), 1);
  EXPECT_EQ(modbus_read_input_registers(ctx, 200, 2, st_regs), -1);
  EXPECT_EQ(errno, EMBXSBUSY);
  ASSERT_EQ(modbus_write_register(ctx, kAdminBase + 2, 0), 1);
  EXPECT_EQ(modbus_read_input_registers(ctx, 200, 2, st_regs), 2);
  // 903: raise a drive fault.
  ASSERT_EQ(modbus_write_register(ctx, kAdminBase + 3, 5), 1);
  ASSERT_EQ(modbus_read_input_registers(ctx, 200, 2, st_regs), 2);
  EXPECT_EQ(st_regs[0], static_cast<std::uint16_t>(hardware::TableMode::kFault));
  EXPECT_EQ(st_regs[1], static_cast<std::uint16_t>(hardware::FaultCode::kDriveFault));
  EXPECT_EQ(modbus_write_register(ctx, kAdminBase + 3, 99), -1);  // no such fault code
  EXPECT_EQ(errno, EMBXILVAL);
  // 904–905: drop 2 blocks; the subscriber sees exactly that loss.
  ASSERT_TRUE((*sub)->Next(5s).ok());
  const std::uint16_t two[2] = {0, 2};
  ASSERT_EQ(modbus_write_registers(ctx, kAdminBase + 4, 2, two), 2);
  Status loss;
  for (int i = 0; i < 50 && loss.ok(); ++i) loss = (*sub)->Next(5s).status();
  EXPECT_NE(loss.message().find("2 sample block(s) lost"), std::string::npos) << loss;
  // 906–907: hold the stream for 0.5 s (float32 ABCD); a 200 ms timeout reports the stall.
  ASSERT_TRUE((*sub)->Next(5s).ok());
  std::uint16_t delay[2];
  const auto bits = std::bit_cast<std::uint32_t>(0.5f);
  delay[0] = static_cast<std::uint16_t>(bits >> 16);
  delay[1] = static_cast<std::uint16_t>(bits & 0xFFFF);
  ASSERT_EQ(modbus_write_registers(ctx, kAdminBase + 6, 2, delay), 2);
  Status stall;
  for (int i = 0; i < 50 && stall.ok(); ++i) stall = (*sub)->Next(200ms).status();
  EXPECT_EQ(stall.code(), StatusCode::kDeadlineExceeded) << stall;
  EXPECT_TRUE((*sub)->Next(5s).ok());  // held blocks are then delivered, none lost
  // Registers between the command block and the admin block do not exist.
  EXPECT_EQ(modbus_read_registers(ctx, 500, 1, st_regs), -1);
  EXPECT_EQ(errno, EMBXILADD);
  modbus_close(ctx);
  modbus_free(ctx);
}

TEST(SimStationTest, TruthDescribesStationAndDut) {
  const std::string id = Id("truth");
  auto st = SimStation::Start(RateTableConfig(id), NoiselessFog());
  ASSERT_TRUE(st.ok()) << st.status();
  const nlohmann::json t = (*st)->Truth();
  EXPECT_EQ(t["station"], id);
  EXPECT_EQ(t["dut"]["kind"], "single_axis_gyro");
  EXPECT_EQ(t["dut"]["input_axis"], "z");
  EXPECT_NEAR(t["site"]["gravity_mps2"].get<double>(), 9.80619777, 1e-8);
  EXPECT_TRUE(t["dut"]["gyro"].contains("scale_factor"));
}

TEST(SimStationTest, ConfigErrorsAreClear) {
  SimStationConfig c = RateTableConfig(Id("bad"));
  c.sample_rate_hz = 300;  // 1/300 s is not a whole number of 1 ms steps
  EXPECT_NE(c.Validate().message().find("whole number of physics steps"), std::string::npos);
  c = RateTableConfig("bad-id");
  EXPECT_FALSE(c.Validate().ok());
  c = RateTableConfig(Id("rate"));
  c.sample_rate_hz = 500;  // the DUT runs at 1 kHz
  EXPECT_NE(SimStation::Start(c, NoiselessFog()).status().message().find("share one time base"),
            std::string::npos);
}

}  // namespace
}  // namespace gyrocal::sim
