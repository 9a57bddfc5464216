#include "gyrocal/sim/table_controller.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "gyrocal/hardware/testing/turntables.h"

namespace gyrocal::sim {
namespace {

namespace rm = hardware::regmap;
using hardware::FaultCode;
using hardware::TableMode;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDt = 1e-3;  // physics step, s

hardware::Capabilities RateTableCaps() {
  hardware::Capabilities c = hardware::testing::RateTable(1000, 200);
  c.vendor = "gyrocal-sim";
  c.model = "rate table";  // read back through the register map
  return c;
}

hardware::Capabilities ExciterCaps() {
  hardware::Capabilities c;
  c.mode_support = hardware::kSupportsSine | hardware::kSupportsShock | hardware::kSupportsPosition;
  c.axes = {hardware::testing::ExciterAxis({.max_rate_dps = 1000,
                                            .max_accel_dps2 = 1e5,
                                            .travel_deg = 30,
                                            .sine_max_hz = 200,
                                            .shock_max_width_s = 0.15})};
  return c;
}

TableControllerConfig Config(hardware::Capabilities caps) {
  TableControllerConfig cfg;
  cfg.capabilities = std::move(caps);
  return cfg;
}

void Simulate(TableController& t, double seconds) {
  const auto n = static_cast<long>(std::llround(seconds / kDt));
  for (long i = 0; i < n; ++i) t.Advance(kDt);
}

rm::CommandBlock Cmd(rm::CommandCode code, double p1 = 0, double p2 = 0, double p3 = 0,
                     std::uint16_t seq = 1, std::uint16_t axis = 0) {
  return rm::CommandBlock{code, axis, p1, p2, p3, seq};
}

TEST(TableControllerTest, HoldRateRampsAndSettlesWithinRampPlusSettleTime) {
  TableController t(Config(RateTableCaps()));
  ASSERT_TRUE(t.Execute(Cmd(rm::CommandCode::kHoldRate, 100, 50), 0).ok());
  EXPECT_EQ(t.mode(), TableMode::kRate);
  // Ramp 100/50 = 2 s; then settle_time 0.5 s; the servo transient (ω_s = 2π·30 rad/s,
  // ζ = 0.8) decays by e^{-ζω_s t}: below the band in well under 0.1 s.
  Simulate(t, 2.0);
  EXPECT_FALSE(t.GetStatus().axes[0].settled);
  Simulate(t, 0.5 + 0.1);
  EXPECT_TRUE(t.GetStatus().axes[0].settled);
  EXPECT_NEAR(t.axis(0).ref_rate_dps, 100, 1e-9);
  // Cogging ripple: d/ω_s² angle error amplitude, times the cogging frequency
  // (100/360·24 Hz = 6.7 Hz) in rate: 0.2/(2π·30)²·2π·6.7 ≈ 2.4e-4 deg/s; bound it by 1e-3.
  EXPECT_NEAR(t.axis(0).rate_dps, 100, 1e-3);
}

TEST(TableControllerTest, WholeRevolutionsAtConstantRateAreExact) {
  TableController t(Config(RateTableCaps()));
  ASSERT_TRUE(t.Execute(Cmd(rm::CommandCode::kHoldRate, 36, 200), 0).ok());
  Simulate(t, 1.0);
  const double a0 = t.axis(0).ref_angle_deg;
  Simulate(t, 10.0);
  // The reference is integrated exactly per segment: 36 deg/s · 10 s = one revolution, to
  // the rounding of summing 10^4 steps of 1 ms (≈ 1e-12 relative).
  EXPECT_NEAR(t.axis(0).ref_angle_deg - a0, 360, 1e-9);
}

TEST(TableControllerTest, MoveToTakesTheShortWayOnAContinuousAxis) {
  TableController t(Config(RateTableCaps()));
  ASSERT_TRUE(t.Execute(Cmd(rm::CommandCode::kMoveTo, 350, 100, 100), 0).ok());
  Simulate(t, 6);
  EXPECT_TRUE(t.GetStatus().axes[0].settled);
  EXPECT_NEAR(t.GetStatus().axes[0].angle_deg, 350, 1e-3);
  EXPECT_NEAR(t.axis(0).angle_deg, -10, 1e-3);  // 0 → 350 is −10 deg the short way
  // From 350 to 10: +20 deg, not -340.
  ASSERT_TRUE(t.Execute(Cmd(rm::CommandCode::kMoveTo, 10, 100, 100, 2), 0).ok());
  Simulate(t, 0.2);
  EXPECT_GT(t.axis(0).ref_rate_dps, 0);
  Simulate(t, 3);
  EXPECT_NEAR(t.GetStatus().axes[0].angle_deg, 10, 1e-3);
  EXPECT_NEAR(t.axis(0).angle_deg, 10, 1e-3);  // unwrapped
  EXPECT_TRUE(t.GetStatus().axes[0].settled);
}

TEST(TableControllerTest, StatusReportsWhenTheLastCommandTookEffect) {
  TableController t(Config(RateTableCaps()));
  EXPECT_EQ(t.GetStatus().command_time_s, 0);  // no command yet
  Simulate(t, 1.5);
  ASSERT_TRUE(t.Execute(Cmd(rm::CommandCode::kHoldRate, 10, 50, 0, 1), 0).ok());
  Simulate(t, 0.25);  // a status read later still names the moment of acceptance
  const hardware::TableStatus st = t.GetStatus();
  EXPECT_NEAR(st.command_time_s, 1.5, 1e-9);  // exact multiples of the 1 ms step
  EXPECT_NEAR(st.time_s, 1.75, 1e-9);
  EXPECT_EQ(st.command_started_s(), st.command_time_s);
  // A refused command leaves it at the last accepted one.
  EXPECT_FALSE(t.Execute(Cmd(rm::CommandCode::kHoldRate, 5000, 50, 0, 2), 0).ok());
  EXPECT_NEAR(t.GetStatus().command_time_s, 1.5, 1e-9);
}

TEST(TableControllerTest, ShockPulseHasTheCommandedShapeThenBrakesToIdle) {
  TableControllerConfig cfg = Config(ExciterCaps());
  cfg.cogging_accel_dps2 = 0;
  TableController t(cfg);
  const double peak = 10000, width = 0.02;
  ASSERT_TRUE(t.Execute(Cmd(rm::CommandCode::kShock, peak, width), 0).ok());
  EXPECT_EQ(t.mode(), TableMode::kShock);
  double max_ref = 0, max_act = 0;
  for (int i = 0; i < 20; ++i) {
    t.Advance(kDt);
    max_ref = std::max(max_ref, t.axis(0).ref_accel_dps2);
    max_act = std::max(max_act, t.axis(0).accel_dps2);
  }
  // The 1 ms grid hits the peak at t = 10 ms exactly.
  EXPECT_NEAR(max_ref, peak, 1e-9 * peak);
  // With feed-forward and no disturbance the servo error stays at rounding level.
  EXPECT_NEAR(max_act, peak, 1e-6 * peak);
  EXPECT_NEAR(t.axis(0).ref_rate_dps, 2 * peak * width / kPi, 1e-9);  // plateau ω_end = 2aT/π
  Simulate(t, 0.2 + 127.4 / 1e5 + 0.01);
  EXPECT_EQ(t.mode(), TableMode::kIdle);
  EXPECT_EQ(t.axis(0).ref_rate_dps, 0);
}

TEST(TableControllerTest, SineReachesItsAmplitudeAfterTheRamp) {
  TableControllerConfig cfg = Config(ExciterCaps());
  cfg.cogging_accel_dps2 = 0;
  TableController t(cfg);
  const double f = 10, amp = 2;
  ASSERT_TRUE(t.Execute(Cmd(rm::CommandCode::kSine, f, amp), 0).ok());
  Simulate(t, 0.5 + 0.6);  // ramp max(2/f, 0.5 s) = 0.5 s, then settle 0.5 s
  EXPECT_TRUE(t.GetStatus().axes[0].settled);
  double lo = 1e9, hi = -1e9;
  for (int i = 0; i < 100; ++i) {  // one period
    t.Advance(kDt);
    lo = std::min(lo, t.axis(0).angle_deg);
    hi = std::max(hi, t.axis(0).angle_deg);
  }
  // 10 Hz on a 1 ms grid samples the crest exactly (t = 25 ms + k·100 ms).
  EXPECT_NEAR((hi - lo) / 2, amp, 1e-6);
}

TEST(TableControllerTest, RefusedCommandsLeaveTheTableAlone) {
  TableController t(Config(RateTableCaps()));
  const Status s = t.Execute(Cmd(rm::CommandCode::kHoldRate, 2000, 0), 0);
  EXPECT_EQ(s.code(), StatusCode::kOutOfRange) << s;
  EXPECT_EQ(t.mode(), TableMode::kIdle);
  std::array<std::uint16_t, rm::kStatusCount> r{};
  ASSERT_TRUE(t.ReadInputRegisters(rm::kInStatusBase, r).ok());
  rm::StatusExtra ex;
  rm::DecodeStatus(r, 1, &ex);
  EXPECT_EQ(ex.command_result, rm::CommandResult::kOutOfLimits);
  EXPECT_EQ(t.Execute(Cmd(rm::CommandCode::kSine, 1, 1), 0).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(t.Execute(Cmd(rm::CommandCode::kHoldRate, 1, 0, 0, 1, 3), 0).code(),
            StatusCode::kInvalidArgument);  // no axis 3
  EXPECT_EQ(t.Execute(Cmd(static_cast<rm::CommandCode>(99)), 0).code(),
            StatusCode::kInvalidArgument);
}

TEST(TableControllerTest, WatchdogStopsTheTableWhenTheHeartbeatStalls) {
  TableController t(Config(RateTableCaps()));
  std::array<std::uint16_t, 1> hb{1};
  ASSERT_TRUE(t.WriteHoldingRegisters(rm::kHoldHeartbeat, hb, 0.0).ok());
  ASSERT_TRUE(t.Execute(Cmd(rm::CommandCode::kHoldRate, 100, 200), 0.0).ok());
  Simulate(t, 1.0);
  hb[0] = 2;
  ASSERT_TRUE(t.WriteHoldingRegisters(rm::kHoldHeartbeat, hb, 0.9).ok());
  t.CheckWatchdog(1.8);  // 0.9 s since the last change: fine
  EXPECT_EQ(t.mode(), TableMode::kRate);
  t.CheckWatchdog(1.95);  // 1.05 s: stop
  EXPECT_EQ(t.mode(), TableMode::kFault);
  EXPECT_EQ(t.GetStatus().fault, FaultCode::kHeartbeatLost);
  EXPECT_FALSE(t.GetStatus().fault_text.empty());
  // Braking: no motion and no reset until at rest.
  EXPECT_EQ(t.Execute(Cmd(rm::CommandCode::kHoldRate, 10, 0, 0, 3), 2.0).code(),
            StatusCode::kFailedPrecondition);
  EXPECT_EQ(t.Execute(Cmd(rm::CommandCode::kResetFault, 0, 0, 0, 4), 2.0).code(),
            StatusCode::kFailedPrecondition);
  Simulate(t, 100.0 / 200 + 0.01);
  EXPECT_EQ(t.axis(0).ref_rate_dps, 0);
  EXPECT_EQ(t.mode(), TableMode::kFault);
  ASSERT_TRUE(t.Execute(Cmd(rm::CommandCode::kResetFault, 0, 0, 0, 5), 2.0).ok());
  EXPECT_EQ(t.mode(), TableMode::kIdle);
  EXPECT_EQ(t.GetStatus().fault, FaultCode::kNone);
}

// The restart sequence of a server: the watchdog is armed from the old client's motion, the
// heartbeat has been stale for seconds, and the new client commands stop (making the station
// safe) before its first heartbeat lands. The table is idle, so it stays idle and no fault.
TEST(TableControllerTest, StopAtIdleWithAStaleHeartbeatDoesNotTripTheWatchdog) {
  TableController t(Config(RateTableCaps()));
  std::array<std::uint16_t, 1> hb{1};
  ASSERT_TRUE(t.WriteHoldingRegisters(rm::kHoldHeartbeat, hb, 0.0).ok());
  ASSERT_TRUE(t.Execute(Cmd(rm::CommandCode::kHoldRate, 100, 200, 0, 1), 0.0).ok());
  Simulate(t, 0.6);
  t.OnAllClientsDisconnected();  // the old client vanished: the table brakes to idle
  Simulate(t, 100.0 / 200 + 0.01);
  ASSERT_EQ(t.mode(), TableMode::kIdle);
  ASSERT_TRUE(t.Execute(Cmd(rm::CommandCode::kStop, 0, 0, 0, 2), 3.0).ok());
  EXPECT_EQ(t.mode(), TableMode::kIdle);
  t.CheckWatchdog(3.2);  // 3.2 s since the last heartbeat change, but at rest
  EXPECT_EQ(t.mode(), TableMode::kIdle);
  EXPECT_EQ(t.GetStatus().fault, FaultCode::kNone) << t.GetStatus().fault_text;
}

TEST(TableControllerTest, CommandBlockExecutesOnceThroughTheRegisters) {
  TableController t(Config(RateTableCaps()));
  std::array<std::uint16_t, rm::kCommandCount> block{};
  rm::EncodeCommand(Cmd(rm::CommandCode::kHoldRate, -50, 100, 0, 7), block);
  ASSERT_TRUE(t.WriteHoldingRegisters(rm::kHoldCommandBase, block, 0).ok());
  EXPECT_EQ(t.mode(), TableMode::kRate);
  EXPECT_EQ(t.GetStatus().command_seq_ack, 7u);
  Simulate(t, 1.0);
  // The same block again (a client retrying after a lost response) does not re-plan.
  const double rate = t.axis(0).ref_rate_dps;
  ASSERT_TRUE(t.WriteHoldingRegisters(rm::kHoldCommandBase, block, 0).ok());
  t.Advance(kDt);
  EXPECT_EQ(t.axis(0).ref_rate_dps, rate);
  std::array<std::uint16_t, rm::kCommandCount> back{};
  ASSERT_TRUE(t.ReadHoldingRegisters(rm::kHoldCommandBase, back).ok());
  EXPECT_EQ(back, block);
  EXPECT_EQ(t.WriteHoldingRegisters(rm::kHoldingCount, std::array<std::uint16_t, 1>{1}, 0).code(),
            StatusCode::kOutOfRange);
  std::array<std::uint16_t, 2> over{};
  EXPECT_EQ(t.ReadInputRegisters(287, over).code(), StatusCode::kOutOfRange);
}

TEST(TableControllerTest, IdentityAndStatusReadBackThroughTheMap) {
  TableController t(Config(RateTableCaps()));
  std::array<std::uint16_t, rm::kIdentityCount> id{};
  std::array<std::uint16_t, rm::kLimitsCount> lim{};
  ASSERT_TRUE(t.ReadInputRegisters(0, id).ok());
  ASSERT_TRUE(t.ReadInputRegisters(rm::kInLimitsBase, lim).ok());
  Result<hardware::Capabilities> caps = rm::DecodeCapabilities(id, lim);
  ASSERT_TRUE(caps.ok()) << caps.status();
  EXPECT_EQ(caps->model, "rate table");
  EXPECT_EQ(caps->axes[0].max_rate_dps, 1000);
  ASSERT_TRUE(t.Execute(Cmd(rm::CommandCode::kHoldRate, 20, 200), 0).ok());
  Simulate(t, 1.0);
  std::array<std::uint16_t, rm::kStatusCount> st{};
  ASSERT_TRUE(t.ReadInputRegisters(rm::kInStatusBase, st).ok());
  rm::StatusExtra ex;
  const hardware::TableStatus s = rm::DecodeStatus(st, 1, &ex);
  EXPECT_EQ(s.mode, TableMode::kRate);
  EXPECT_NEAR(s.time_s, 1.0, 1e-9);
  EXPECT_NEAR(s.axes[0].rate_dps, 20, 1e-3);
  EXPECT_EQ(ex.target[0], 20);
  EXPECT_GE(s.heartbeat_counter, 1000u);
}

TEST(TableControllerTest, DisconnectStopsAndLimitedTravelFaults) {
  TableController t(Config(RateTableCaps()));
  ASSERT_TRUE(t.Execute(Cmd(rm::CommandCode::kHoldRate, 100, 200), 0).ok());
  Simulate(t, 1);
  t.OnAllClientsDisconnected();
  EXPECT_EQ(t.mode(), TableMode::kStopping);
  Simulate(t, 0.51);
  EXPECT_EQ(t.mode(), TableMode::kIdle);
  EXPECT_EQ(t.GetStatus().fault, FaultCode::kNone);

  // A pulse too long for a ±30 deg exciter: 15000 deg/s² for 0.1 s sweeps αT²/π = 47.7 deg.
  TableController x(Config(ExciterCaps()));
  ASSERT_TRUE(x.Execute(Cmd(rm::CommandCode::kShock, 15000, 0.1), 0).ok());
  Simulate(x, 0.2);
  EXPECT_EQ(x.mode(), TableMode::kFault);
  EXPECT_EQ(x.GetStatus().fault, FaultCode::kPositionLimit);
}

// ---- the owner lease (docs/modbus-register-map.md §9), through the registers ----

Status WriteLease(TableController& t, std::uint64_t owner, std::uint16_t beat,
                  rm::LeaseCommand command, double lease_s, double wall_s) {
  std::array<std::uint16_t, rm::kLeaseCount> r{};
  rm::EncodeLease({owner, beat, command, lease_s}, r);
  return t.WriteHoldingRegisters(rm::kHoldLeaseBase, r, wall_s);
}

Status WriteOwned(TableController& t, const rm::CommandBlock& b, std::uint64_t owner,
                  double wall_s) {
  std::array<std::uint16_t, rm::kOwnedCommandCount> r{};
  rm::EncodeOwnedCommand(b, owner, r);
  return t.WriteHoldingRegisters(rm::kHoldCommandBase, r, wall_s);
}

Status WriteUnowned(TableController& t, const rm::CommandBlock& b, double wall_s) {
  std::array<std::uint16_t, rm::kCommandCount> r{};
  rm::EncodeCommand(b, r);
  return t.WriteHoldingRegisters(rm::kHoldCommandBase, r, wall_s);
}

constexpr std::uint64_t kOwnerA = 0xA11CE;
constexpr std::uint64_t kOwnerB = 0xB0B;

TEST(TableControllerLeaseTest, AClaimStartsAnEpochAndRefusesEveryOtherSender) {
  TableController t(Config(RateTableCaps()));
  // Before any lease: version 1, a block under no owner id runs.
  ASSERT_TRUE(WriteUnowned(t, Cmd(rm::CommandCode::kHoldRate, 10, 200, 0, 5), 0).ok());
  Simulate(t, 0.2);
  ASSERT_TRUE(WriteLease(t, kOwnerA, 1, rm::LeaseCommand::kClaim, 3, 0.1).ok());
  hardware::TableStatus st = t.GetStatus();
  EXPECT_EQ(st.owner_id, kOwnerA);
  EXPECT_DOUBLE_EQ(st.lease_left_s, 3);
  EXPECT_EQ(st.command_seq_ack, 0u);  // the owner's sequence starts afresh
  EXPECT_EQ(st.command_time_s, 0);
  EXPECT_EQ(t.mode(), TableMode::kStopping);  // the motion of the earlier epoch stops

  std::array<std::uint16_t, rm::kLeaseCount> lease_before{};
  ASSERT_TRUE(t.ReadHoldingRegisters(rm::kHoldLeaseBase, lease_before).ok());
  EXPECT_EQ(WriteLease(t, kOwnerB, 1, rm::LeaseCommand::kClaim, 3, 0.2).code(),
            StatusCode::kFailedPrecondition);
  EXPECT_EQ(WriteLease(t, kOwnerB, 1, rm::LeaseCommand::kRelease, 3, 0.2).code(),
            StatusCode::kFailedPrecondition);
  std::array<std::uint16_t, rm::kLeaseCount> lease_after{};
  ASSERT_TRUE(t.ReadHoldingRegisters(rm::kHoldLeaseBase, lease_after).ok());
  EXPECT_EQ(lease_after, lease_before);  // refused requests are not stored
  EXPECT_EQ(t.owner_id(), kOwnerA);

  // Blocks under no owner id or another's, and heartbeats on register 0: refused.
  const Status unowned = WriteUnowned(t, Cmd(rm::CommandCode::kHoldRate, -10, 0, 0, 1), 0.3);
  EXPECT_EQ(unowned.code(), StatusCode::kFailedPrecondition) << unowned;
  EXPECT_NE(unowned.message().find("owned by 0x00000000000a11ce"), std::string::npos) << unowned;
  std::array<std::uint16_t, rm::kStatusCount> regs{};
  ASSERT_TRUE(t.ReadInputRegisters(rm::kInStatusBase, regs).ok());
  rm::StatusExtra extra;
  st = rm::DecodeStatus(regs, 1, &extra);
  EXPECT_EQ(extra.command_result, rm::CommandResult::kNotOwner);
  EXPECT_EQ(st.owner_id, kOwnerA);  // and the status names the owner
  EXPECT_NEAR(st.lease_left_s, 2.8, 1e-6);
  EXPECT_EQ(WriteOwned(t, Cmd(rm::CommandCode::kStop, 0, 0, 0, 1), kOwnerB, 0.3).code(),
            StatusCode::kFailedPrecondition);
  EXPECT_EQ(
      t.WriteHoldingRegisters(rm::kHoldHeartbeat, std::array<std::uint16_t, 1>{9}, 0.3).code(),
      StatusCode::kFailedPrecondition);
  EXPECT_EQ(t.GetStatus().command_seq_ack, 0u);

  // The owner's block runs, with seq 1 of its epoch.
  ASSERT_TRUE(WriteOwned(t, Cmd(rm::CommandCode::kHoldRate, 20, 200, 0, 1), kOwnerA, 0.4).ok());
  EXPECT_EQ(t.mode(), TableMode::kRate);
  EXPECT_EQ(t.GetStatus().command_seq_ack, 1u);
  // A claim by the owner again is a renewal: same epoch.
  ASSERT_TRUE(WriteLease(t, kOwnerA, 2, rm::LeaseCommand::kClaim, 3, 0.5).ok());
  EXPECT_EQ(t.GetStatus().command_seq_ack, 1u);
  EXPECT_EQ(t.mode(), TableMode::kRate);
}

TEST(TableControllerLeaseTest, OnlyTheOwnersChangedRenewalFeedsTheWatchdog) {
  for (const bool renew : {false, true}) {
    SCOPED_TRACE(renew ? "the owner renews" : "only others beat");
    TableController t(Config(RateTableCaps()));
    ASSERT_TRUE(WriteLease(t, kOwnerA, 1, rm::LeaseCommand::kClaim, 10, 0).ok());
    ASSERT_TRUE(WriteOwned(t, Cmd(rm::CommandCode::kHoldRate, 20, 200, 0, 1), kOwnerA, 0).ok());
    for (const double wall : {0.3, 0.6, 0.9}) {
      EXPECT_FALSE(t.WriteHoldingRegisters(
                        rm::kHoldHeartbeat,
                        std::array<std::uint16_t, 1>{static_cast<std::uint16_t>(wall * 10)}, wall)
                       .ok());
      EXPECT_FALSE(WriteLease(t, kOwnerB, 7, rm::LeaseCommand::kRenew, 10, wall).ok());
      // Without a change the owner's renewal is accepted but is no sign of a live owner.
      const auto beat = static_cast<std::uint16_t>(renew ? wall * 10 : 1);
      EXPECT_TRUE(WriteLease(t, kOwnerA, beat, rm::LeaseCommand::kRenew, 10, wall).ok());
    }
    t.CheckWatchdog(1.05);
    if (renew) {
      EXPECT_EQ(t.mode(), TableMode::kRate);
      EXPECT_NEAR(t.lease_left_s(), 9.85, 1e-9);
    } else {
      EXPECT_EQ(t.mode(), TableMode::kFault);
      EXPECT_EQ(t.GetStatus().fault, FaultCode::kHeartbeatLost);
      EXPECT_NEAR(t.lease_left_s(), 8.95, 1e-9);  // the unchanged renewals did not extend it
    }
  }
}

TEST(TableControllerLeaseTest, ALapsedLeaseStopsTheTableAndFreesIt) {
  TableController t(Config(RateTableCaps()));
  ASSERT_TRUE(WriteLease(t, kOwnerA, 1, rm::LeaseCommand::kClaim, 0.5, 0).ok());
  ASSERT_TRUE(WriteOwned(t, Cmd(rm::CommandCode::kHoldRate, 20, 200, 0, 1), kOwnerA, 0).ok());
  ASSERT_TRUE(WriteLease(t, kOwnerA, 2, rm::LeaseCommand::kRenew, 0.5, 0.3).ok());
  t.CheckWatchdog(0.79);
  EXPECT_EQ(t.owner_id(), kOwnerA);
  EXPECT_EQ(t.mode(), TableMode::kRate);
  t.CheckWatchdog(0.81);
  EXPECT_EQ(t.owner_id(), 0u);
  EXPECT_EQ(t.lease_left_s(), 0);
  EXPECT_EQ(t.mode(), TableMode::kFault);
  EXPECT_EQ(t.GetStatus().fault, FaultCode::kHeartbeatLost);
  EXPECT_EQ(t.GetStatus().fault_text, "owner lease lapsed");
  // The old owner's renewal and blocks are refused: its lease is gone.
  EXPECT_EQ(WriteLease(t, kOwnerA, 3, rm::LeaseCommand::kRenew, 0.5, 0.82).code(),
            StatusCode::kFailedPrecondition);
  const Status s = WriteOwned(t, Cmd(rm::CommandCode::kStop, 0, 0, 0, 2), kOwnerA, 0.82);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition) << s;
  EXPECT_NE(s.message().find("holds no live lease"), std::string::npos) << s;
  // Another owner takes it: a new epoch.
  ASSERT_TRUE(WriteLease(t, kOwnerB, 1, rm::LeaseCommand::kClaim, 3, 0.85).ok());
  EXPECT_EQ(t.owner_id(), kOwnerB);
  EXPECT_EQ(t.GetStatus().command_seq_ack, 0u);
}

TEST(TableControllerLeaseTest, AnotherClientsEmergencyStopRunsOutsideTheOwnersSequence) {
  TableController t(Config(RateTableCaps()));
  ASSERT_TRUE(WriteLease(t, kOwnerA, 1, rm::LeaseCommand::kClaim, 3, 0).ok());
  ASSERT_TRUE(WriteOwned(t, Cmd(rm::CommandCode::kHoldRate, 20, 200, 0, 1), kOwnerA, 0).ok());
  // Its seq equals the owner's last: it runs all the same, and the ack stays the owner's.
  ASSERT_TRUE(WriteUnowned(t, Cmd(rm::CommandCode::kEmergencyStop, 0, 0, 0, 1), 0.1).ok());
  EXPECT_EQ(t.mode(), TableMode::kEmergencyStop);
  EXPECT_EQ(t.GetStatus().command_seq_ack, 1u);
  Simulate(t, 0.2);
  ASSERT_TRUE(WriteOwned(t, Cmd(rm::CommandCode::kResetFault, 0, 0, 0, 2), kOwnerA, 0.3).ok());
  EXPECT_EQ(t.mode(), TableMode::kIdle);
  EXPECT_EQ(t.GetStatus().command_seq_ack, 2u);
}

TEST(TableControllerLeaseTest, ReleaseStopsAMovingTableAndBadLeaseRequestsAreRefused) {
  TableController t(Config(RateTableCaps()));
  ASSERT_TRUE(WriteLease(t, kOwnerA, 1, rm::LeaseCommand::kClaim, 3, 0).ok());
  ASSERT_TRUE(WriteOwned(t, Cmd(rm::CommandCode::kHoldRate, 20, 200, 0, 1), kOwnerA, 0).ok());
  ASSERT_TRUE(WriteLease(t, kOwnerA, 2, rm::LeaseCommand::kRelease, 3, 0.1).ok());
  EXPECT_EQ(t.owner_id(), 0u);
  EXPECT_EQ(t.mode(), TableMode::kStopping);
  EXPECT_EQ(t.GetStatus().fault, FaultCode::kNone);
  ASSERT_TRUE(WriteLease(t, kOwnerB, 1, rm::LeaseCommand::kRelease, 3, 0.1).ok());  // nothing
  // Free again: version 1 (a block under no owner id runs, continuing the sequence).
  ASSERT_TRUE(WriteUnowned(t, Cmd(rm::CommandCode::kStop, 0, 0, 0, 2), 0.2).ok());
  EXPECT_EQ(t.GetStatus().command_seq_ack, 2u);

  EXPECT_EQ(WriteLease(t, 0, 1, rm::LeaseCommand::kClaim, 3, 0.3).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(WriteLease(t, kOwnerA, 1, rm::LeaseCommand::kClaim, 0.05, 0.3).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(WriteLease(t, kOwnerA, 1, rm::LeaseCommand::kClaim, 4000, 0.3).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(WriteLease(t, kOwnerA, 1, static_cast<rm::LeaseCommand>(9), 3, 0.3).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(WriteLease(t, kOwnerA, 1, rm::LeaseCommand::kRenew, 3, 0.3).code(),
            StatusCode::kFailedPrecondition);  // nothing to renew
  // Shapes: a part of the owner id, or the lease tail without its owner id.
  EXPECT_EQ(
      t.WriteHoldingRegisters(rm::kHoldOwnerId + 1, std::array<std::uint16_t, 2>{1, 2}, 0.3).code(),
      StatusCode::kInvalidArgument);
  EXPECT_EQ(
      t.WriteHoldingRegisters(rm::kHoldOwnerId + 4, std::array<std::uint16_t, 4>{1, 1, 0, 0}, 0.3)
          .code(),
      StatusCode::kInvalidArgument);
  EXPECT_EQ(t.owner_id(), 0u);
}

}  // namespace
}  // namespace gyrocal::sim
