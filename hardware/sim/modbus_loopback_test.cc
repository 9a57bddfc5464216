// ModbusTurntable (our client) against TableStation (the simulated controller) over real
// TCP on 127.0.0.1, plus a raw libmodbus client standing in for a third-party one.
#include <gtest/gtest.h>
#include <modbus.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <functional>
#include <optional>
#include <thread>

#include "gyrocal/common/clock.h"
#include "gyrocal/hardware/modbus_registers.h"
#include "gyrocal/hardware/modbus_turntable.h"
#include "gyrocal/hardware/testing/turntables.h"
#include "gyrocal/sim/table_station.h"

namespace gyrocal {
namespace {

namespace rm = hardware::regmap;
using hardware::FaultCode;
using hardware::TableMode;
using namespace std::chrono_literals;

hardware::Capabilities RateTable() {
  hardware::Capabilities c = hardware::testing::RateTable(1000, 500);
  c.vendor = "gyrocal-sim";  // the identity is read back over the wire
  c.model = "single-axis rate table";
  c.serial = "SIM-RT-1";
  c.firmware = "sim-1";
  return c;
}

std::unique_ptr<sim::TableStation> StartStation(double speed = 20,
                                                Clock& clock = SystemClock::Instance(),
                                                int port = 0) {
  sim::TableStationOptions o;
  o.table.capabilities = RateTable();
  o.speed = speed;
  o.clock = &clock;
  o.port = port;
  Result<std::unique_ptr<sim::TableStation>> st = sim::TableStation::Start(o);
  EXPECT_TRUE(st.ok()) << st.status();
  return st.ok() ? *std::move(st) : nullptr;
}

hardware::ModbusTurntableOptions ClientOptions(int port) {
  hardware::ModbusTurntableOptions o;
  o.port = port;
  o.response_timeout = 300ms;
  o.reconnect_backoff_min = 50ms;
  o.reconnect_backoff_max = 200ms;
  return o;
}

// Polls `done` until it holds: a deadline of real time that only keeps a broken build from
// hanging.
bool Eventually(const std::function<bool()>& done) {
  return SystemClock::Instance().WaitFor(done, 30s, {}, 1ms);
}

// Moves a station's ManualClock by `d` once its physics thread waits on it (the only waiter),
// then waits until the physics has run up to the new time: the watchdog has seen it.
void AdvanceStation(ManualClock& clock, sim::TableStation& station, std::chrono::microseconds d) {
  ASSERT_TRUE(Eventually([&] { return clock.waiters() == 1; }));
  const double target = station.sim_time_s() +
                        1e-6 * static_cast<double>(d.count()) * station.speed() -
                        1.5e-3;  // the remainder of one physics step (1 ms) may still be owed
  clock.Advance(d);
  ASSERT_TRUE(Eventually([&] { return station.sim_time_s() >= target; }));
}

// A port nothing listens on: a station's, closed again.
int ClosedPort() {
  auto station = StartStation();
  return station ? station->port() : 0;
}

// Polls `pred` on the status until it holds or `wall` passes (the condition is about
// simulated time; the deadline only keeps a broken build from hanging).
template <class Pred>
bool WaitFor(hardware::Turntable& t, Pred pred, std::chrono::milliseconds wall = 5000ms) {
  const auto end = std::chrono::steady_clock::now() + wall;
  while (std::chrono::steady_clock::now() < end) {
    Result<hardware::TableStatus> s = t.ReadStatus();
    if (s.ok() && pred(*s)) return true;
    std::this_thread::sleep_for(10ms);
  }
  return false;
}

TEST(ModbusLoopbackTest, ReadsIdentityAndDrivesARateStep) {
  auto station = StartStation();
  ASSERT_TRUE(station);
  auto table = hardware::ModbusTurntable::Connect(ClientOptions(station->port()));
  ASSERT_TRUE(table.ok()) << table.status();
  Result<hardware::Capabilities> caps = (*table)->GetCapabilities();
  ASSERT_TRUE(caps.ok());
  EXPECT_EQ(caps->model, "single-axis rate table");
  EXPECT_EQ(caps->serial, "SIM-RT-1");
  EXPECT_EQ(caps->axes.at(0).max_rate_dps, 1000);
  ASSERT_TRUE((*table)->HoldRate({0, 100, 500}).ok());
  ASSERT_TRUE(WaitFor(**table, [](const hardware::TableStatus& s) {
    return s.mode == TableMode::kRate && s.all_settled();
  }));
  Result<hardware::TableStatus> st = (*table)->ReadStatus();
  ASSERT_TRUE(st.ok());
  // Settled means within the rate band: 1e-3 + 1e-5·100 deg/s.
  EXPECT_NEAR(st->axes[0].rate_dps, 100, 2e-3);
  EXPECT_GT(st->time_s, 0.7);  // ramp 0.2 s + settle 0.5 s of simulated time
  ASSERT_TRUE((*table)->Stop().ok());
  EXPECT_TRUE(
      WaitFor(**table, [](const hardware::TableStatus& s) { return s.mode == TableMode::kIdle; }));
}

TEST(ModbusLoopbackTest, LimitsAreRefusedBeforeSending) {
  auto station = StartStation();
  ASSERT_TRUE(station);
  auto table = hardware::ModbusTurntable::Connect(ClientOptions(station->port()));
  ASSERT_TRUE(table.ok()) << table.status();
  std::uint32_t ack_before = 0;
  station->WithController(
      [&](sim::TableController& c) { ack_before = c.GetStatus().command_seq_ack; });
  const Status s = (*table)->HoldRate({0, 1500, 0});
  EXPECT_EQ(s.code(), StatusCode::kOutOfRange) << s;
  EXPECT_EQ((*table)->Sine({0, 10, 1}).code(), StatusCode::kInvalidArgument);  // no sine mode
  station->WithController([&](sim::TableController& c) {
    EXPECT_EQ(c.GetStatus().command_seq_ack, ack_before);  // nothing reached the controller
    EXPECT_EQ(c.mode(), TableMode::kIdle);
  });
}

TEST(ModbusLoopbackTest, RefusalByTheControllerCarriesItsReason) {
  auto station = StartStation();
  ASSERT_TRUE(station);
  auto table = hardware::ModbusTurntable::Connect(ClientOptions(station->port()));
  ASSERT_TRUE(table.ok()) << table.status();
  station->WithController([](sim::TableController& c) {
    c.InjectFault(FaultCode::kDriveFault, "amplifier over-temperature");
  });
  const Status s = (*table)->HoldRate({0, 10, 0});
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition) << s;
  EXPECT_NE(s.message().find("not_allowed_now"), std::string::npos) << s;
  EXPECT_NE(s.message().find("amplifier over-temperature"), std::string::npos) << s;
  ASSERT_TRUE(WaitFor(**table, [](const hardware::TableStatus& st) {
    return st.fault == FaultCode::kDriveFault && st.axes[0].rate_dps == 0;
  }));
  const Status reset = (*table)->ResetFault();
  EXPECT_TRUE(reset.ok()) << reset;
  EXPECT_TRUE((*table)->HoldRate({0, 10, 0}).ok());
}

TEST(ModbusLoopbackTest, ExceptionsMapToStatuses) {
  auto station = StartStation();
  ASSERT_TRUE(station);
  auto table = hardware::ModbusTurntable::Connect(ClientOptions(station->port()));
  ASSERT_TRUE(table.ok()) << table.status();
  station->SetExceptionCode(MODBUS_EXCEPTION_SLAVE_OR_SERVER_BUSY);
  Result<hardware::TableStatus> st = (*table)->ReadStatus();
  EXPECT_EQ(st.status().code(), StatusCode::kUnavailable) << st.status();
  // Named by its code, as the table's documentation and Modbus tools name it.
  EXPECT_NE(st.status().message().find("read status: Modbus exception 06 ("), std::string::npos)
      << st.status();
  station->SetExceptionCode(MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS);
  st = (*table)->ReadStatus();
  EXPECT_EQ(st.status().code(), StatusCode::kFailedPrecondition) << st.status();
  EXPECT_NE(st.status().message().find("Modbus exception 02 ("), std::string::npos) << st.status();
  station->SetExceptionCode(0);
  EXPECT_TRUE((*table)->ReadStatus().ok());  // the device answered each time: still connected
  EXPECT_EQ((*table)->connections(), 1);
}

TEST(ModbusLoopbackTest, ReconnectsWithBackoffAfterTheLinkDrops) {
  auto station = StartStation();
  ASSERT_TRUE(station);
  auto table = hardware::ModbusTurntable::Connect(ClientOptions(station->port()));
  ASSERT_TRUE(table.ok()) << table.status();
  ASSERT_TRUE((*table)->HoldRate({0, 50, 0}).ok());
  station->DropConnections();
  // The heartbeat or the next request notices the drop; the next call reconnects (the first
  // attempt is immediate, later ones back off). Meanwhile the controller stopped the table
  // when its last client went, and the client's first request after reconnecting is a stop.
  const auto end = std::chrono::steady_clock::now() + 5s;
  while ((*table)->connections() < 2 && std::chrono::steady_clock::now() < end) {
    static_cast<void>((*table)->ReadStatus());
    std::this_thread::sleep_for(10ms);
  }
  ASSERT_EQ((*table)->connections(), 2);
  Result<hardware::TableStatus> after = (*table)->ReadStatus();
  ASSERT_TRUE(after.ok()) << after.status();
  EXPECT_TRUE(after->mode == TableMode::kStopping || after->mode == TableMode::kIdle)
      << hardware::TableModeName(after->mode);
  EXPECT_EQ((*table)->connections(), 2);
  // After the reconnect a new command is executed, not mistaken for a repeat.
  EXPECT_TRUE((*table)->HoldRate({0, -20, 0}).ok());
  EXPECT_TRUE(WaitFor(**table, [](const hardware::TableStatus& s) {
    return s.mode == TableMode::kRate && s.axes[0].rate_dps < -19.9;
  }));
}

TEST(ModbusLoopbackTest, SineShockMoveAndEmergencyStopOverTheWire) {
  sim::TableStationOptions o;
  hardware::Capabilities& c = o.table.capabilities;
  c.model = "exciter";
  c.mode_support = hardware::kSupportsSine | hardware::kSupportsShock | hardware::kSupportsPosition;
  c.axes = {hardware::testing::ExciterAxis({.max_rate_dps = 600,
                                            .max_accel_dps2 = 1e5,
                                            .travel_deg = 90,
                                            .sine_max_hz = 200,
                                            .shock_max_width_s = 0.1})};
  o.speed = 10;
  o.physics_step_s = 1e-4;
  auto station = sim::TableStation::Start(o);
  ASSERT_TRUE(station.ok()) << station.status();
  auto table = hardware::ModbusTurntable::Connect(ClientOptions((*station)->port()));
  ASSERT_TRUE(table.ok()) << table.status();
  ASSERT_TRUE((*table)->MoveTo({0, 30, 0, 0}).ok());
  EXPECT_TRUE(WaitFor(**table, [](const hardware::TableStatus& s) {
    return s.mode == TableMode::kPosition && s.all_settled() &&
           std::abs(s.axes[0].angle_deg - 30) < 1e-3;
  }));
  ASSERT_TRUE((*table)->Sine({0, 5, 2}).ok());
  EXPECT_TRUE(WaitFor(**table, [](const hardware::TableStatus& s) {
    return s.mode == TableMode::kSine && s.all_settled();
  }));
  ASSERT_TRUE((*table)->Stop().ok());
  EXPECT_TRUE(
      WaitFor(**table, [](const hardware::TableStatus& s) { return s.mode == TableMode::kIdle; }));
  ASSERT_TRUE((*table)->Shock({0, 5000, 0.01}).ok());
  EXPECT_TRUE(WaitFor(**table, [](const hardware::TableStatus& s) {
    // During the plateau the table turns at 2aT/π = 31.8 deg/s.
    return s.mode == TableMode::kShock && std::abs(s.axes[0].rate_dps - 31.83) < 0.1;
  }));
  ASSERT_TRUE((*table)->EmergencyStop().ok());
  Result<hardware::TableStatus> st = (*table)->ReadStatus();
  ASSERT_TRUE(st.ok());
  EXPECT_EQ(st->mode, TableMode::kEmergencyStop);
  EXPECT_EQ((*table)->Sine({0, 5, 1}).code(), StatusCode::kFailedPrecondition);
  EXPECT_TRUE(WaitFor(**table, [](const hardware::TableStatus& s) {
    return std::abs(s.axes[0].rate_dps) < 1e-3;  // at rest up to the cogging residual
  }));
  EXPECT_TRUE((*table)->ResetFault().ok());
  st = (*table)->ReadStatus();
  ASSERT_TRUE(st.ok());
  EXPECT_EQ(st->mode, TableMode::kIdle);
  EXPECT_EQ(st->fault, FaultCode::kNone);
}

TEST(ModbusLoopbackTest, FailsFastDuringBackoffWhenTheTableIsGone) {
  auto station = StartStation();
  ASSERT_TRUE(station);
  // The client's backoff runs on a clock that only the test moves: it cannot elapse between
  // the calls below however slowly they run.
  ManualClock clock(0);
  hardware::ModbusTurntableOptions o = ClientOptions(station->port());
  o.clock = &clock;
  auto table = hardware::ModbusTurntable::Connect(o);
  ASSERT_TRUE(table.ok()) << table.status();
  station.reset();  // the controller process dies
  Status s;
  EXPECT_TRUE(Eventually([&] {
    s = (*table)->ReadStatus().status();
    return !s.ok();
  }));
  EXPECT_EQ(s.code(), StatusCode::kUnavailable) << s;
  // Reconnecting fails (connection refused) and arms the backoff: the next call within
  // reconnect_backoff_min (50 ms) fails without trying, and says when it will.
  Status again = (*table)->ReadStatus().status();
  if (again.message().find("next reconnect attempt") == std::string::npos) {
    again = (*table)->ReadStatus().status();
  }
  EXPECT_EQ(again.code(), StatusCode::kUnavailable);
  EXPECT_NE(again.message().find("next reconnect attempt"), std::string::npos) << again;
  EXPECT_EQ((*table)->Stop().code(), StatusCode::kUnavailable);
}

TEST(ModbusLoopbackTest, ConnectFailsClearlyWithoutAServer) {
  int port = 0;
  {
    auto station = StartStation();
    ASSERT_TRUE(station);
    port = station->port();
  }
  auto table = hardware::ModbusTurntable::Connect(ClientOptions(port));
  ASSERT_FALSE(table.ok());
  EXPECT_EQ(table.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(table.status().message().find("127.0.0.1"), std::string::npos) << table.status();
}

// A server restarted after a crash: the table came to rest when the old client vanished, and
// it has seen no heartbeat change for longer than the watchdog's 1 s. The new client's first
// motion command, sent the moment it connects, must not trip the watchdog: Connect() writes a
// changed heartbeat before it returns.
TEST(ModbusLoopbackTest, AClientConnectingAfterAStaleHeartbeatCanMoveAtOnce) {
  ManualClock station_clock(0);  // the station's time, watchdog included, moves as we say
  auto station = StartStation(/*speed=*/1, station_clock);
  ASSERT_TRUE(station);
  modbus_t* ctx = modbus_new_tcp("127.0.0.1", station->port());
  ASSERT_NE(ctx, nullptr);
  ASSERT_EQ(modbus_connect(ctx), 0) << modbus_strerror(errno);
  // The old client: one heartbeat, a motion command (arms the watchdog), then it vanishes.
  ASSERT_EQ(modbus_write_register(ctx, rm::kHoldHeartbeat, 7), 1) << modbus_strerror(errno);
  std::array<std::uint16_t, rm::kCommandCount> block{};
  rm::EncodeCommand({rm::CommandCode::kHoldRate, 0, 30, 0, 0, 1}, block);
  ASSERT_EQ(modbus_write_registers(ctx, rm::kHoldCommandBase, rm::kCommandCount, block.data()),
            rm::kCommandCount)
      << modbus_strerror(errno);
  modbus_close(ctx);
  modbus_free(ctx);
  // Losing its last client stops the table without a fault (at rest within 0.06 s, before
  // the watchdog's 1 s); then 1.3 s pass with no heartbeat.
  ASSERT_TRUE(Eventually([&] {
    TableMode m = TableMode::kRate;
    station->WithController([&](sim::TableController& c) { m = c.mode(); });
    return m != TableMode::kRate;
  }));
  AdvanceStation(station_clock, *station, 200ms);
  AdvanceStation(station_clock, *station, 1100ms);

  // The new client's own clock never moves: the only heartbeat it writes is Connect's.
  ManualClock client_clock(0);
  hardware::ModbusTurntableOptions o = ClientOptions(station->port());
  o.clock = &client_clock;
  auto table = hardware::ModbusTurntable::Connect(o);
  ASSERT_TRUE(table.ok()) << table.status();
  ASSERT_TRUE((*table)->HoldRate({0, 20, 500}).ok());
  AdvanceStation(station_clock, *station, 300ms);  // the watchdog checks at the new time
  Result<hardware::TableStatus> st = (*table)->ReadStatus();
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->fault, FaultCode::kNone) << st->fault_text;
  EXPECT_EQ(st->mode, TableMode::kRate) << hardware::TableModeName(st->mode);
  ASSERT_TRUE((*table)->Stop().ok());
}

// A client that commands motion and then never writes the heartbeat (as a crashed server
// would): the controller must stop the table by itself after 1 s of wall time (the
// station's clock).
TEST(ModbusLoopbackTest, ControllerStopsTheTableWhenTheHeartbeatStalls) {
  ManualClock clock(0);  // the station's wall time: its watchdog sees what we advance
  auto station = StartStation(/*speed=*/1, clock);
  ASSERT_TRUE(station);
  modbus_t* ctx = modbus_new_tcp("127.0.0.1", station->port());
  ASSERT_NE(ctx, nullptr);
  ASSERT_EQ(modbus_connect(ctx), 0) << modbus_strerror(errno);
  std::array<std::uint16_t, rm::kCommandCount> block{};
  rm::EncodeCommand({rm::CommandCode::kHoldRate, 0, 30, 0, 0, 1}, block);
  ASSERT_EQ(modbus_write_registers(ctx, rm::kHoldCommandBase, rm::kCommandCount, block.data()),
            rm::kCommandCount)
      << modbus_strerror(errno);
  std::array<std::uint16_t, rm::kStatusCount> st{};
  AdvanceStation(clock, *station, 700ms);
  ASSERT_EQ(modbus_read_input_registers(ctx, rm::kInStatusBase, rm::kStatusCount, st.data()),
            rm::kStatusCount);
  EXPECT_EQ(rm::DecodeStatus(st, 1).mode, TableMode::kRate);  // 0.7 s < 1 s: still running
  AdvanceStation(clock, *station, 600ms);
  ASSERT_EQ(modbus_read_input_registers(ctx, rm::kInStatusBase, rm::kStatusCount, st.data()),
            rm::kStatusCount);
  const hardware::TableStatus s = rm::DecodeStatus(st, 1);
  EXPECT_EQ(s.mode, TableMode::kFault);
  EXPECT_EQ(s.fault, FaultCode::kHeartbeatLost);
  // Unsupported function codes and addresses outside the map are Modbus exceptions.
  std::uint8_t bits[8];
  EXPECT_EQ(modbus_read_bits(ctx, 0, 8, bits), -1);
  EXPECT_EQ(errno, EMBXILFUN);
  EXPECT_EQ(modbus_read_input_registers(ctx, 280, 10, st.data()), -1);
  EXPECT_EQ(errno, EMBXILADD);
  EXPECT_EQ(modbus_write_register(ctx, rm::kHoldingCount, 1), -1);
  EXPECT_EQ(errno, EMBXILADD);
  modbus_close(ctx);
  modbus_free(ctx);
}

// The heartbeat thread writes one changed value per heartbeat_period of the client's clock,
// after the one Connect writes.
TEST(ModbusLoopbackTest, TheHeartbeatIsPacedByTheClientsClock) {
  auto station = StartStation();
  ASSERT_TRUE(station);
  ManualClock clock(0);
  hardware::ModbusTurntableOptions o = ClientOptions(station->port());
  o.clock = &clock;
  auto table = hardware::ModbusTurntable::Connect(o);
  ASSERT_TRUE(table.ok()) << table.status();
  const auto beat = [&] {
    std::array<std::uint16_t, 1> r{};
    station->WithController([&](sim::TableController& c) {
      EXPECT_TRUE(c.ReadHoldingRegisters(rm::kHoldHeartbeat, r).ok());
    });
    return r[0];
  };
  ASSERT_TRUE(Eventually([&] { return clock.waiters() == 1; }));  // waits out its period
  const std::uint16_t first = beat();
  for (int k = 1; k <= 3; ++k) {
    clock.Advance(o.heartbeat_period);
    ASSERT_TRUE(Eventually([&] {
      return beat() == static_cast<std::uint16_t>(first + k) && clock.waiters() == 1;
    })) << "heartbeat "
        << k;
  }
  clock.Advance(o.heartbeat_period / 2);  // half a period: none is due
  ASSERT_TRUE(Eventually([&] { return clock.waiters() == 1; }));
  EXPECT_EQ(beat(), static_cast<std::uint16_t>(first + 3));
  clock.Advance(o.heartbeat_period / 2);
  EXPECT_TRUE(Eventually([&] { return beat() == static_cast<std::uint16_t>(first + 4); }));
}

// ModbusTurntable::Connect(o) on a thread of its own, so that the test can move the client's
// clock while it retries; join `client` before reading `table`.
struct BackgroundConnect {
  explicit BackgroundConnect(const hardware::ModbusTurntableOptions& o)
      : client([this, o] {
          table = hardware::ModbusTurntable::Connect(o);
          done = true;
        }) {}
  std::optional<Result<std::unique_ptr<hardware::ModbusTurntable>>> table;
  std::atomic<bool> done{false};
  std::thread client;
};

// connect_timeout: a table that starts listening after the client's first attempt is
// connected at the next attempt, after one backoff of the client's clock.
TEST(ModbusLoopbackTest, ConnectRetriesUntilTheTableListens) {
  const int port = ClosedPort();
  ASSERT_NE(port, 0);
  ManualClock clock(0);
  hardware::ModbusTurntableOptions o = ClientOptions(port);
  o.clock = &clock;
  o.connect_timeout = 10s;
  BackgroundConnect connect(o);
  auto& [table, done, client] = connect;
  // Refused: the client now waits out reconnect_backoff_min on its clock.
  EXPECT_TRUE(Eventually([&] { return clock.waiters() == 1; }));
  EXPECT_FALSE(done.load());
  auto station = StartStation(20, SystemClock::Instance(), port);
  clock.Advance(o.reconnect_backoff_min);
  if (!Eventually([&] { return done.load(); })) clock.Advance(o.connect_timeout);  // unblock
  client.join();
  ASSERT_TRUE(station);
  ASSERT_TRUE(table->ok()) << table->status();
  EXPECT_EQ((**table)->connections(), 1);
  EXPECT_EQ(clock.NowUs(), 50'000);  // one backoff
  EXPECT_TRUE((**table)->ReadStatus().ok());
}

// connect_timeout: with nothing listening the client tries until its deadline (on its
// clock), backing off 50, 100, 200, 200 ... ms, and says how long it tried.
TEST(ModbusLoopbackTest, ConnectGivesUpAtItsTimeoutSayingHowLongItTried) {
  const int port = ClosedPort();
  ASSERT_NE(port, 0);
  ManualClock clock(0);
  hardware::ModbusTurntableOptions o = ClientOptions(port);
  o.clock = &clock;
  o.connect_timeout = 1s;
  BackgroundConnect connect(o);
  auto& [table, done, client] = connect;
  while (!done) {  // each time the client waits, its clock moves on by 50 ms
    if (!Eventually([&] { return done.load() || clock.waiters() == 1; })) {
      ADD_FAILURE() << "the client neither waits nor returns";
      clock.Advance(o.connect_timeout);
      break;
    }
    if (!done) clock.Advance(50ms);
  }
  client.join();
  ASSERT_TRUE(table.has_value());
  const Status& s = table->status();
  EXPECT_EQ(s.code(), StatusCode::kUnavailable) << s;
  EXPECT_NE(s.message().find("cannot connect to turntable at 127.0.0.1:" + std::to_string(port)),
            std::string::npos)
      << s;
  // Attempts at 0, 50, 150, 350, 550, 750, 950 and 1000 ms.
  EXPECT_NE(s.message().find("(8 attempts in 1 s)"), std::string::npos) << s;
  EXPECT_EQ(clock.NowUs(), 1'000'000);
}

// ---- one owner per table (docs/modbus-register-map.md §9) ----

hardware::ModbusTurntableOptions OwnerOptions(int port, std::uint64_t owner,
                                              Clock& clock = SystemClock::Instance()) {
  hardware::ModbusTurntableOptions o = ClientOptions(port);
  o.owner_id = owner;
  o.clock = &clock;
  return o;
}

// A station whose time (its watchdog and the lease included) moves only as the test says,
// and an owner on a clock of its own that nobody moves: after Connect's claim it renews
// nothing, as a hung or stalled server would.
struct StalledOwnerRig {
  explicit StalledOwnerRig(std::uint64_t owner_id)
      : station(StartStation(/*speed=*/1, station_clock)),
        owner(station ? hardware::ModbusTurntable::Connect(
                            OwnerOptions(station->port(), owner_id, owner_clock))
                      : Result<std::unique_ptr<hardware::ModbusTurntable>>(
                            UnavailableError("no station"))) {}
  ManualClock station_clock{0};
  ManualClock owner_clock{0};
  std::unique_ptr<sim::TableStation> station;
  Result<std::unique_ptr<hardware::ModbusTurntable>> owner;
};

// A raw libmodbus connection: any other Modbus client.
struct RawClient {
  explicit RawClient(int port) : ctx(modbus_new_tcp("127.0.0.1", port)) {
    if (ctx != nullptr && modbus_connect(ctx) != 0) {
      modbus_free(ctx);
      ctx = nullptr;
    }
  }
  ~RawClient() {
    if (ctx == nullptr) return;
    modbus_close(ctx);
    modbus_free(ctx);
  }
  RawClient(const RawClient&) = delete;
  RawClient& operator=(const RawClient&) = delete;
  modbus_t* ctx;
};

TEST(ModbusLoopbackTest, TheOwnerLeaseOutlastsTwoHeartbeats) {
  hardware::ModbusTurntableOptions o;
  o.owner_lease = 1ms;
  EXPECT_TRUE(o.Validate().ok());  // no owner id: no lease
  o.owner_id = 7;
  EXPECT_EQ(o.Validate().code(), StatusCode::kInvalidArgument);
  o.owner_lease = 200ms;  // 2 × heartbeat_period
  EXPECT_TRUE(o.Validate().ok());
  o.owner_lease = 2h;
  EXPECT_EQ(o.Validate().code(), StatusCode::kInvalidArgument);
  o.owner_lease = hardware::ModbusTurntableOptions{}.owner_lease;
  EXPECT_TRUE(o.Validate().ok());
  EXPECT_EQ(o.owner_lease, 3s);
}

TEST(ModbusLoopbackTest, ASecondClientIsRefusedAndTheRefusalNamesTheOwner) {
  auto station = StartStation();
  ASSERT_TRUE(station);
  auto owner = hardware::ModbusTurntable::Connect(OwnerOptions(station->port(), 0xA11CE));
  ASSERT_TRUE(owner.ok()) << owner.status();
  Result<hardware::TableStatus> st = (*owner)->ReadStatus();
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->owner_id, 0xA11CEu);
  EXPECT_GT(st->lease_left_s, 0);  // 3 s, renewed by every heartbeat
  EXPECT_LE(st->lease_left_s, 3);

  // Another owner, and a client claiming nothing (its heartbeat is refused): both named.
  for (const std::uint64_t other : {std::uint64_t{0xB0B}, std::uint64_t{0}}) {
    auto second = hardware::ModbusTurntable::Connect(OwnerOptions(station->port(), other));
    ASSERT_FALSE(second.ok());
    const Status& s = second.status();
    EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition) << s;
    EXPECT_NE(s.message().find("turntable at 127.0.0.1:" + std::to_string(station->port()) +
                               " is owned by 0x00000000000a11ce (lease "),
              std::string::npos)
        << s;
    EXPECT_NE(s.message().find(" s left)"), std::string::npos) << s;
  }
  ASSERT_TRUE((*owner)->HoldRate({0, 20, 0}).ok());
  station->WithController([](sim::TableController& c) {
    EXPECT_EQ(c.mode(), TableMode::kRate);
    EXPECT_EQ(c.owner_id(), 0xA11CEu);
  });
}

// A read-only connection looks at an owned table without touching it: it reads the
// capabilities and who holds the lease, sends no command (Stop included) and no heartbeat,
// and its destructor sends nothing: the owner's motion and sequence go on undisturbed.
TEST(ModbusLoopbackTest, AReadOnlyConnectionReadsAnOwnedTableAndSendsNothing) {
  auto station = StartStation();
  ASSERT_TRUE(station);
  hardware::ModbusTurntableOptions bad = OwnerOptions(station->port(), 0xA11CE);
  bad.read_only = true;
  EXPECT_EQ(bad.Validate().code(), StatusCode::kInvalidArgument);  // reads claim nothing

  auto owner = hardware::ModbusTurntable::Connect(OwnerOptions(station->port(), 0xA11CE));
  ASSERT_TRUE(owner.ok()) << owner.status();
  ASSERT_TRUE((*owner)->HoldRate({0, 20, 0}).ok());
  Result<hardware::TableStatus> before = (*owner)->ReadStatus();
  ASSERT_TRUE(before.ok()) << before.status();
  {
    hardware::ModbusTurntableOptions o = ClientOptions(station->port());
    o.read_only = true;
    auto reader = hardware::ModbusTurntable::Connect(o);
    ASSERT_TRUE(reader.ok()) << reader.status();
    Result<hardware::Capabilities> caps = (*reader)->GetCapabilities();
    ASSERT_TRUE(caps.ok()) << caps.status();
    EXPECT_FALSE(caps->axes.empty());
    Result<hardware::TableStatus> st = (*reader)->ReadStatus();
    ASSERT_TRUE(st.ok()) << st.status();
    EXPECT_EQ(st->owner_id, 0xA11CEu);
    EXPECT_EQ(st->mode, TableMode::kRate);
    for (const Status& s :
         {(*reader)->Stop(), (*reader)->EmergencyStop(), (*reader)->HoldRate({0, 10, 0})}) {
      EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition) << s;
      EXPECT_NE(s.message().find("read-only"), std::string::npos) << s;
    }
  }  // the reader's destructor: nothing sent
  Result<hardware::TableStatus> after = (*owner)->ReadStatus();
  ASSERT_TRUE(after.ok()) << after.status();
  EXPECT_EQ(after->mode, TableMode::kRate);
  EXPECT_EQ(after->command_seq_ack, before->command_seq_ack);  // no block reached it
  station->WithController([](sim::TableController& c) {
    EXPECT_EQ(c.mode(), TableMode::kRate);
    EXPECT_EQ(c.owner_id(), 0xA11CEu);
  });
  ASSERT_TRUE((*owner)->Stop().ok());  // the owner's next block is executed
  station->WithController([](sim::TableController& c) { EXPECT_NE(c.mode(), TableMode::kRate); });
}

// A hung owner: after Connect's claim its heartbeat never comes again (its clock does not
// move). Another client writes heartbeats all along; they are refused and do not count, so
// the controller's watchdog stops the table after 1 s as if nobody were there.
TEST(ModbusLoopbackTest, AnotherClientsHeartbeatDoesNotKeepTheTableAliveForASilentOwner) {
  StalledOwnerRig rig(0x0E);
  ASSERT_TRUE(rig.station);
  auto& [station_clock, owner_clock, station, owner] = rig;
  ASSERT_TRUE(owner.ok()) << owner.status();
  ASSERT_TRUE((*owner)->HoldRate({0, 30, 0}).ok());
  RawClient other(station->port());
  ASSERT_NE(other.ctx, nullptr);
  std::uint16_t beat = 100;
  for (const auto step : {300ms, 300ms, 300ms}) {
    AdvanceStation(station_clock, *station, step);
    EXPECT_EQ(modbus_write_register(other.ctx, rm::kHoldHeartbeat, ++beat), -1);
    EXPECT_EQ(errno, EMBXILVAL);
  }
  Result<hardware::TableStatus> st = (*owner)->ReadStatus();
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->mode, TableMode::kRate);  // 0.9 s: not yet
  AdvanceStation(station_clock, *station, 200ms);
  st = (*owner)->ReadStatus();
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->mode, TableMode::kFault);
  EXPECT_EQ(st->fault, FaultCode::kHeartbeatLost) << st->fault_text;
}

// The owner stalls (its clock stands still) past its lease: the lease lapses and another
// owner takes the table; the old owner's next command is refused naming the new one. Once
// the new owner is gone, the old one's heartbeat claims the table again (a new epoch).
TEST(ModbusLoopbackTest, ALapsedLeaseFreesTheTableForAnotherOwner) {
  StalledOwnerRig rig(0xA);
  ASSERT_TRUE(rig.station);
  auto& [station_clock, a_clock, station, a] = rig;
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE((*a)->Stop().ok());  // at rest: the lapse faults nothing
  auto refused = hardware::ModbusTurntable::Connect(OwnerOptions(station->port(), 0xB));
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("owned by 0x000000000000000a (lease 3.0 s left)"),
            std::string::npos)
      << refused.status();

  AdvanceStation(station_clock, *station, 3100ms);  // A's lease (3 s) lapses
  station->WithController([](sim::TableController& c) { EXPECT_EQ(c.owner_id(), 0u); });
  auto b = hardware::ModbusTurntable::Connect(OwnerOptions(station->port(), 0xB));
  ASSERT_TRUE(b.ok()) << b.status();
  const Status s = (*a)->MoveTo({0, 180, 0, 0});
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition) << s;
  EXPECT_NE(s.message().find("not_owner: owned by 0x000000000000000b (lease "), std::string::npos)
      << s;
  ASSERT_TRUE((*b)->HoldRate({0, 10, 0}).ok());
  Result<hardware::TableStatus> st = (*b)->ReadStatus();
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->owner_id, 0xBu);
  EXPECT_EQ(st->command_seq_ack, 1u);  // B's epoch: its own sequence
  EXPECT_EQ(st->mode, TableMode::kRate);

  b->reset();  // stops and releases
  ASSERT_TRUE(Eventually([&] { return a_clock.waiters() == 1; }));
  a_clock.Advance(100ms);  // A's next heartbeat finds the lease free and claims it
  ASSERT_TRUE(Eventually([&] {
    std::uint64_t owner = 0;
    station->WithController([&](sim::TableController& c) { owner = c.owner_id(); });
    return owner == 0xA;
  }));
  ASSERT_TRUE((*a)->MoveTo({0, 180, 0, 0}).ok());
  station->WithController([](sim::TableController& c) {
    EXPECT_EQ(c.mode(), TableMode::kPosition);
    EXPECT_EQ(c.GetStatus().command_seq_ack, 1u);  // A's new epoch
  });
}

// An owner's life: a dropped link is reconnected by its heartbeat thread (no call needed)
// and claimed again, a renewal of the lease it still holds; the destructor stops the table
// and then releases the lease, so that the next owner need not wait for it to lapse.
TEST(ModbusLoopbackTest, AnOwnerKeepsItsLeaseAcrossADroppedLinkAndReleasesItAtTheEnd) {
  auto station = StartStation();
  ASSERT_TRUE(station);
  auto a = hardware::ModbusTurntable::Connect(OwnerOptions(station->port(), 0xA));
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE((*a)->HoldRate({0, 50, 0}).ok());
  station->DropConnections();
  ASSERT_TRUE(Eventually([&] { return (*a)->connections() == 2; }));
  Result<hardware::TableStatus> st = (*a)->ReadStatus();
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->owner_id, 0xAu);
  EXPECT_TRUE(st->mode == TableMode::kStopping || st->mode == TableMode::kIdle)
      << hardware::TableModeName(st->mode);
  EXPECT_TRUE((*a)->HoldRate({0, -20, 0}).ok());
  auto b = hardware::ModbusTurntable::Connect(OwnerOptions(station->port(), 0xB));
  EXPECT_EQ(b.status().code(), StatusCode::kFailedPrecondition) << b.status();

  st = (*a)->ReadStatus();
  ASSERT_TRUE(st.ok()) << st.status();
  a->reset();
  station->WithController([&](sim::TableController& c) {
    EXPECT_TRUE(c.mode() == TableMode::kStopping || c.mode() == TableMode::kIdle)
        << hardware::TableModeName(c.mode());
    EXPECT_EQ(c.GetStatus().command_seq_ack, st->command_seq_ack + 1);  // its stop, accepted
    EXPECT_EQ(c.owner_id(), 0u);                                        // then the release
    EXPECT_EQ(c.GetStatus().fault, FaultCode::kNone);
  });
  b = hardware::ModbusTurntable::Connect(OwnerOptions(station->port(), 0xB));
  EXPECT_TRUE(b.ok()) << b.status();
}

// The old sequence collision: another client writes a block whose `seq` is the one the
// owner sends next. Before the owner lease, that block executed, the owner's stop was taken
// for a repeat and skipped, and Stop() reported success with the table still turning.
TEST(ModbusLoopbackTest, TheOwnersStopIsNeverSkippedWhateverAnotherClientSends) {
  auto station = StartStation();
  ASSERT_TRUE(station);
  hardware::ModbusTurntableOptions o = ClientOptions(station->port());
  o.owner_id = 0x5EED;
  auto owner = hardware::ModbusTurntable::Connect(o);
  ASSERT_TRUE(owner.ok()) << owner.status();
  ASSERT_TRUE((*owner)->HoldRate({0, 50, 0}).ok());
  RawClient other(station->port());
  ASSERT_NE(other.ctx, nullptr);
  std::array<std::uint16_t, rm::kStatusCount> st{};
  ASSERT_EQ(modbus_read_input_registers(other.ctx, rm::kInStatusBase, rm::kStatusCount, st.data()),
            rm::kStatusCount);
  const auto next = static_cast<std::uint16_t>(st[rm::kStCommandSeqAck] + 1);
  std::array<std::uint16_t, rm::kCommandCount> block{};
  rm::EncodeCommand({rm::CommandCode::kHoldRate, 0, -30, 0, 0, next}, block);
  static_cast<void>(
      modbus_write_registers(other.ctx, rm::kHoldCommandBase, rm::kCommandCount, block.data()));
  const Status stop = (*owner)->Stop();
  TableMode mode = TableMode::kRate;
  station->WithController([&](sim::TableController& c) { mode = c.mode(); });
  if (stop.ok()) {
    EXPECT_TRUE(mode == TableMode::kStopping || mode == TableMode::kIdle)
        << "Stop() reported success, the table is in " << hardware::TableModeName(mode);
  }
  EXPECT_TRUE(stop.ok()) << stop;
}

}  // namespace
}  // namespace gyrocal
