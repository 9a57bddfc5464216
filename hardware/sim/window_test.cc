// AcquireWindow on a simulated station over loopback Modbus and DDS.
#include "gyrocal/hardware/window.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <optional>
#include <span>
#include <vector>
#include "gyrocal/common/clock.h"
#include "gyrocal/hardware/dds_samples.h"
#include "gyrocal/hardware/modbus_turntable.h"
#include "gyrocal/hardware/testing/turntables.h"
#include "gyrocal/sim/presets.h"
#include "gyrocal/sim/sim_station.h"

namespace gyrocal::hardware {
namespace {

using namespace std::chrono_literals;

struct Rig {
  std::unique_ptr<DdsAcquisition> acq;
  std::unique_ptr<sim::SimStation> station;
  std::unique_ptr<ModbusTurntable> table;
};

Rig Start(const char* tag, double speed) {
  sim::SimStationConfig c;
  c.id = std::string(tag) + "_" + std::to_string(::getpid());
  Capabilities& caps = c.table.table.capabilities;
  caps.mode_support = kSupportsPosition | kSupportsRate | kSupportsShock;
  AxisLimits a = testing::RateAxis(500, 1e4);
  a.shock_max_peak_dps2 = 5000;
  a.shock_min_width_s = 0.005;
  a.shock_max_width_s = 0.1;
  caps.axes = {a};
  c.sample_rate_hz = 1000;
  c.block_samples = 50;
  c.table.speed = speed;
  Result<sim::GyroErrorParams> p = sim::GyroPreset("fog-analog");
  EXPECT_TRUE(p.ok());
  Rig r;
  auto acq = DdsAcquisition::Create(c.id);
  EXPECT_TRUE(acq.ok()) << acq.status();
  r.acq = *std::move(acq);
  auto st = sim::SimStation::Start(c, *sim::MakeSingleAxisGyroDut(*p, {}, 2, 1));
  EXPECT_TRUE(st.ok()) << st.status();
  r.station = *std::move(st);
  ModbusTurntableOptions mo;
  mo.port = r.station->modbus_port();
  auto t = ModbusTurntable::Connect(mo);
  EXPECT_TRUE(t.ok()) << t.status();
  r.table = *std::move(t);
  return r;
}

std::function<Result<double>()> Command(ModbusTurntable& t, std::function<Status()> cmd) {
  return [&t, cmd]() -> Result<double> {
    GYROCAL_RETURN_IF_ERROR(cmd());
    GYROCAL_ASSIGN_OR_RETURN(TableStatus s, t.ReadStatus());
    return s.command_started_s();
  };
}

TEST(AcquireWindowTest, SettledWindowAfterARateCommand) {
  Rig r = Start("win_rate", 20);
  WindowRequest q;
  q.samples = 500;
  q.channels = {"table.axis0.rate", "dut.out"};
  q.command = Command(*r.table, [&] { return r.table->HoldRate({0, 90, 0}); });
  Result<Window> w = AcquireWindow(*r.acq, q);
  ASSERT_TRUE(w.ok()) << w.status();
  ASSERT_EQ(w->rows, 500u);
  ASSERT_EQ(w->channels.size(), 2u);
  EXPECT_EQ(w->channels[1].unit, "mV");
  // Ramp 90/1e4 s, then settled: every row within the rate band 1e-3 + 1e-5·90 deg/s.
  for (std::size_t i = 0; i < w->rows; ++i) ASSERT_NEAR(w->column(0)[i], 90, 2e-3) << i;
  EXPECT_EQ(*w->Find("dut.out"), 1u);
  EXPECT_FALSE(w->Find("nope").ok());
  // The stream's numbers of the first and last row say the rows are contiguous.
  ASSERT_TRUE(w->first_sample.has_value() && w->last_sample.has_value());
  EXPECT_EQ(*w->last_sample - *w->first_sample + 1, w->rows);
}

// Between two windows nobody reads the stream: the reader's history (256 blocks) overflows
// while the server is idle between jobs or waits out a retry's backoff. That gap lies before
// the next window and is no loss of its data, so the window succeeds; a gap inside a
// window is still DATA_LOSS (ServiceFaultTest).
TEST(AcquireWindowTest, ABacklogThatOverflowedBetweenWindowsIsNotALoss) {
  Rig r = Start("win_idle", 20);  // 1000 Hz in blocks of 50 at 20x: 400 blocks per second
  WindowRequest q;
  q.samples = 200;
  q.channels = {"dut.out"};
  Result<Window> first = AcquireWindow(*r.acq, q);
  ASSERT_TRUE(first.ok()) << first.status();
  // 600 blocks (30 station s) published while nobody reads: the history overflowed.
  const std::uint64_t published = r.station->blocks_published();
  ASSERT_TRUE(SystemClock::Instance().WaitFor(
      [&] { return r.station->blocks_published() >= published + 600; }, 60s));
  Result<Window> second = AcquireWindow(*r.acq, q);
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_EQ(second->rows, 200u);
  EXPECT_EQ(r.acq->checker().losses(), 0u);
  // Fresh data: the second window starts after the idle time, not inside the backlog.
  EXPECT_GT(second->t0_s, first->t0_s + 20.0);  // 600 blocks = 30 station s later
  ASSERT_TRUE(first->last_sample && second->first_sample && second->last_sample);
  EXPECT_GT(*second->first_sample, *first->last_sample + 20000);  // 30 s at 1 kHz later
  EXPECT_EQ(*second->last_sample - *second->first_sample + 1, second->rows);
}

TEST(AcquireWindowTest, LongWindowsReportProgressEachTenth) {
  Rig r = Start("win_progress", 50);
  WindowRequest q;
  q.duration_s = 60;  // >= 60 s: reported; 60 000 rows at 1 kHz in blocks of 50
  q.channels = {"dut.out"};
  q.command = Command(*r.table, [&] { return r.table->HoldRate({0, 10, 0}); });
  std::vector<std::pair<double, double>> seen;
  q.on_progress = [&](double done, double total) { seen.emplace_back(done, total); };
  Result<Window> w = AcquireWindow(*r.acq, q);
  ASSERT_TRUE(w.ok()) << w.status();
  ASSERT_EQ(w->rows, 60000u);
  // Block boundaries (every 0.05 s) fall on every tenth of 60 s, so each tenth is reported
  // exactly once, when it is reached; the last tenth completes the window instead.
  ASSERT_EQ(seen.size(), 9u);
  for (std::size_t i = 0; i < seen.size(); ++i) {
    EXPECT_NEAR(seen[i].first, 6.0 * static_cast<double>(i + 1), 0.05 + 1e-9) << i;
    EXPECT_DOUBLE_EQ(seen[i].second, 60.0);
  }
  WindowRequest shorter = q;  // a window under 60 s is not reported
  seen.clear();
  shorter.duration_s = 59;
  ASSERT_TRUE(AcquireWindow(*r.acq, shorter).ok());
  EXPECT_TRUE(seen.empty());
}

TEST(AcquireWindowTest, PreWindowHoldsTheStateBeforeAShock) {
  Rig r = Start("win_shock", 5);
  WindowRequest q;
  q.samples = 200;
  q.wait_settled = false;
  q.pre_s = 0.05;
  q.channels = {"table.axis0.rate"};
  q.command = Command(*r.table, [&] { return r.table->Shock({0, 4000, 0.02}); });
  Result<Window> w = AcquireWindow(*r.acq, q);
  ASSERT_TRUE(w.ok()) << w.status();
  ASSERT_EQ(w->rows, 50u + 200u);  // 50 ms before the acknowledgement at 1 kHz, then 200
  // The pre rows and the rows after the command are one contiguous run of the stream.
  ASSERT_TRUE(w->first_sample.has_value() && w->last_sample.has_value());
  EXPECT_EQ(*w->last_sample - *w->first_sample + 1, w->rows);
  for (std::size_t i = 0; i < 50; ++i) ASSERT_NEAR(w->column(0)[i], 0, 1e-3) << i;
  // Within 200 ms after the command the 20 ms pulse has reached its plateau 2aT/π = 50.9.
  EXPECT_NEAR(w->column(0)[w->rows - 1], 2 * 4000 * 0.02 / 3.14159265358979323846, 0.05);
}

// With a sink the rows go to it as they arrive, whole rows a block at a time, after the
// layout and the window's row count; the Window returned holds no data.
TEST(AcquireWindowTest, ASinkGetsTheLayoutFirstThenEveryRowAndTheWindowKeepsNone) {
  Rig r = Start("win_sink", 5);
  WindowRequest q;
  q.samples = 430;  // not a whole number of 50-sample blocks
  q.wait_settled = false;
  q.pre_s = 0.05;
  q.channels = {"table.axis0.rate", "dut.out"};
  q.command = Command(*r.table, [&] { return r.table->Shock({0, 4000, 0.02}); });
  std::optional<Window> layout;
  std::vector<double> got;
  std::size_t calls = 0;
  q.sink.begin = [&](const Window& l) -> Status {
    EXPECT_FALSE(layout.has_value());
    EXPECT_TRUE(got.empty());
    layout = l;
    return Status::Ok();
  };
  q.sink.rows = [&](std::span<const double> v) -> Status {
    EXPECT_TRUE(layout.has_value());
    EXPECT_EQ(v.size() % 2, 0u);  // whole rows
    // The first with the pre rows, then at most a block each.
    EXPECT_LE(v.size(), 2u * (calls == 0 ? 50 + 50 : 50)) << calls;
    got.insert(got.end(), v.begin(), v.end());
    ++calls;
    return Status::Ok();
  };
  Result<Window> w = AcquireWindow(*r.acq, q);
  ASSERT_TRUE(w.ok()) << w.status();
  ASSERT_TRUE(layout.has_value());
  EXPECT_EQ(layout->rows, 50u + 430u);  // announced before the first row
  EXPECT_TRUE(layout->data.empty());
  ASSERT_EQ(layout->channels.size(), 2u);
  EXPECT_EQ(layout->channels[1].name, "dut.out");
  EXPECT_EQ(w->rows, 480u);
  EXPECT_TRUE(w->data.empty());
  EXPECT_EQ(w->t0_s, layout->t0_s);
  EXPECT_EQ(w->dt_s, layout->dt_s);
  EXPECT_EQ(w->session, layout->session);
  ASSERT_EQ(got.size(), 2u * 480);
  EXPECT_GE(calls, 9u);  // 430 rows after the pre rows: one call per block
  // The rows are the window's: at rest before the shock, and 200 ms after the command at
  // the plateau 2aT/π (as PreWindowHoldsTheStateBeforeAShock sees it).
  for (std::size_t i = 0; i < 50; ++i) ASSERT_NEAR(got[2 * i], 0, 1e-3) << i;
  EXPECT_NEAR(got[2 * 249], 2 * 4000 * 0.02 / 3.14159265358979323846, 0.05);
  // An error of the sink ends the window with it, from begin or from the rows.
  q.sink.begin = [](const Window&) { return ResourceExhaustedError("no space left"); };
  EXPECT_EQ(AcquireWindow(*r.acq, q).status().code(), StatusCode::kResourceExhausted);
  std::size_t rows = 0;
  q.sink.begin = [](const Window&) { return Status::Ok(); };
  q.sink.rows = [&](std::span<const double> v) -> Status {
    rows += v.size() / 2;
    return rows > 100 ? UnavailableError("input/output error") : Status::Ok();
  };
  EXPECT_EQ(AcquireWindow(*r.acq, q).status().code(), StatusCode::kUnavailable);
  EXPECT_LT(rows, 480u);  // stopped there
}

TEST(AcquireWindowTest, LeavingSettledMidWindowAbortsAndStopCancels) {
  Rig r = Start("win_abort", 20);
  WindowRequest q;
  q.samples = 100000;  // 100 s of station time: the fault comes first
  q.command = Command(*r.table, [&] { return r.table->HoldRate({0, 20, 0}); });
  // The fault strikes once the first tenth of the window is recorded.
  q.on_progress = [&](double, double) {
    r.station->table().WithController(
        [](sim::TableController& c) { c.InjectFault(FaultCode::kDriveFault, "test"); });
  };
  Result<Window> w = AcquireWindow(*r.acq, q);
  EXPECT_EQ(w.status().code(), StatusCode::kAborted) << w.status();
  EXPECT_NE(w.status().message().find("left its settled state"), std::string::npos);

  std::stop_source stop;
  stop.request_stop();
  WindowRequest q2;
  q2.samples = 10;
  EXPECT_EQ(AcquireWindow(*r.acq, q2, stop.get_token()).status().code(), StatusCode::kCancelled);
  WindowRequest q3;
  q3.samples = 10;
  q3.channels = {"no.such.channel"};
  EXPECT_EQ(AcquireWindow(*r.acq, q3).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace gyrocal::hardware
