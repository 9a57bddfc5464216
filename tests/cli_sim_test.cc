// `gyrocal sim` and `gyrocal record` as a user runs them: the lab in one process, a
// recording client in another, talking Modbus TCP and DDS over loopback.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <thread>

#include "gyrocal/hardware/modbus_turntable.h"
#include "gyrocal/hardware/testing/turntables.h"
#include "gyrocal/io/data_file.h"
#include "gyrocal/sim/table_station.h"
#include "tests/cli_test_util.h"

namespace gyrocal::clitest {
namespace {

using nlohmann::json;

class SimCliTest : public CliTest {};

// Ports from the pid keep parallel test processes apart (20000–29999 on loopback).
int PortFor(int offset) { return 20000 + (::getpid() * 7 + offset) % 10000; }

TEST_F(SimCliTest, LabRunsAndARecordingArrivesThroughModbusAndDds) {
  const int port = PortFor(0);
  const std::string station = "rt_" + std::to_string(::getpid());
  const std::string lab = File("lab.toml");
  std::ofstream(lab) << "[site]\nlatitude_deg = 45\n\n[[station]]\nid = \"" << station
                     << "\"\nkind = \"rate_table\"\nport = " << port
                     << "\nsample_rate_hz = 200\nblock_samples = 20\nphysics_step_s = 0.005\n";
  ProcessResult sim;
  std::thread lab_thread([&] {
    sim = RunGyrocal(
        {"sim", "--config", lab, "--speed", "20", "--duration", "4", "--truth-dir", File("truth")});
  });
  // Started at once: record retries its first connection until the station listens.
  const std::string out = File("rec.csv");
  const ProcessResult rec =
      RunGyrocal({"record", "--station", station, "--port", std::to_string(port), "--hold-rate-dps",
                  "36", "--wait-settled", "--duration", "10", "--select",
                  "rate_dps=table.axis0.rate,output=dut.out", "--output", out});
  lab_thread.join();
  ASSERT_TRUE(rec.ExitedWith(0)) << ::testing::PrintToString(rec);
  ASSERT_TRUE(sim.ExitedWith(0)) << ::testing::PrintToString(sim);
  EXPECT_NE(sim.out.find("modbus 127.0.0.1:" + std::to_string(port)), std::string::npos) << sim.out;
  EXPECT_NE(sim.out.find("gyrocal sim: ready, 1 stations"), std::string::npos);
  EXPECT_NE(sim.out.find("gyrocal sim: stopped"), std::string::npos);
  EXPECT_NE(rec.err.find("recorded 2000 samples"), std::string::npos) << rec.err;

  Result<io::DataFile> f = io::DataFile::Open(out);
  ASSERT_TRUE(f.ok()) << f.status();
  ASSERT_EQ(f->rows(), 2000u);  // 10 s of station time at 200 Hz
  EXPECT_EQ(f->column_names(), (std::vector<std::string>{"t", "rate_dps", "output"}));
  Result<SampleView> rate = f->Column(1);
  ASSERT_TRUE(rate.ok());
  // Settled means within the rate band 1e-3 + 1e-5·36 deg/s of the command.
  for (std::size_t i = 0; i < f->rows(); ++i) ASSERT_NEAR((*rate)[i], 36, 1.4e-3) << i;
  const json truth = json::parse(ReadBytes(File("truth/" + station + ".json")));
  EXPECT_EQ(truth["kind"], "rate_table");
  EXPECT_EQ(truth["modbus_port"], port);
  EXPECT_EQ(truth["dut"]["gyro"]["scale_factor"]["unit"], "mV/(deg/s)");
  const json index = json::parse(ReadBytes(File("truth/lab.json")));
  EXPECT_EQ(index["stations"][0]["dds_topic"], "gyrocal_samples_" + station);
}

TEST_F(SimCliTest, BadLabFilesAndRecordArgumentsAreOneLineErrors) {
  const std::string lab = File("bad.toml");
  std::ofstream(lab) << "[[station]]\nid = \"a\"\nkind = \"rate_table\"\nspeeed = 2\n";
  ProcessResult r = RunGyrocal({"sim", "--config", lab, "--duration", "1"});
  EXPECT_TRUE(r.ExitedWith(2)) << ::testing::PrintToString(r);
  EXPECT_NE(r.err.find("unknown key station[1].speeed"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
  r = RunGyrocal({"sim", "--config", File("missing.toml")});
  EXPECT_TRUE(r.ExitedWith(2)) << ::testing::PrintToString(r);
  r = RunGyrocal(
      {"record", "--station", "x", "--port", "1", "--duration", "1", "--output", File("o.txt")});
  EXPECT_TRUE(r.ExitedWith(2)) << ::testing::PrintToString(r);
  EXPECT_NE(r.err.find(".csv or .npy"), std::string::npos) << r.err;
  // --connect-timeout 0: one attempt (the default retries for 5 s; the retry has its own test).
  r = RunGyrocal({"record", "--station", "x", "--port", std::to_string(PortFor(1)), "--duration",
                  "1", "--connect-timeout", "0", "--output", File("o.csv")});
  EXPECT_FALSE(r.ExitedWith(0));  // nothing listens there
  EXPECT_NE(r.err.find("cannot connect to turntable"), std::string::npos) << r.err;
}

TEST_F(SimCliTest, RecordRetriesItsFirstConnectionUntilItsConnectTimeout) {
  ProcessResult r =
      RunGyrocal({"record", "--station", "x", "--port", std::to_string(PortFor(2)), "--duration",
                  "1", "--connect-timeout", "0.3", "--output", File("o.csv")});
  EXPECT_TRUE(r.ExitedWith(1)) << ::testing::PrintToString(r);  // UNAVAILABLE
  EXPECT_NE(r.err.find("cannot connect to turntable at 127.0.0.1:" + std::to_string(PortFor(2))),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find(" attempts in "), std::string::npos) << r.err;  // it did retry
  r = RunGyrocal({"record", "--station", "x", "--port", "1", "--duration", "1", "--connect-timeout",
                  "-1", "--output", File("o.csv")});
  EXPECT_TRUE(r.ExitedWith(2)) << ::testing::PrintToString(r);
  EXPECT_NE(r.err.find("--connect-timeout must be 0 to 3600 s"), std::string::npos) << r.err;
}

// One owner per table (docs/simulator.md): a table another client holds is not touched;
// record says who holds it, in one line.
TEST_F(SimCliTest, RecordIsRefusedWhileAnotherOwnerHoldsTheTable) {
  sim::TableStationOptions so;
  so.table.capabilities = hardware::testing::RateTable(500, 250);
  Result<std::unique_ptr<sim::TableStation>> station = sim::TableStation::Start(so);
  ASSERT_TRUE(station.ok()) << station.status();
  hardware::ModbusTurntableOptions mo;
  mo.port = (*station)->port();
  mo.owner_id = 0xC0FFEE;
  auto owner = hardware::ModbusTurntable::Connect(mo);
  ASSERT_TRUE(owner.ok()) << owner.status();
  ASSERT_TRUE((*owner)->HoldRate({0, 20, 0}).ok());
  const ProcessResult r =
      RunGyrocal({"record", "--station", "x", "--port", std::to_string((*station)->port()),
                  "--hold-rate-dps", "-50", "--duration", "1", "--output", File("o.csv")});
  EXPECT_THAT(r, IsBadInput(::testing::HasSubstr(
                     "turntable at 127.0.0.1:" + std::to_string((*station)->port()) +
                     " is owned by 0x0000000000c0ffee (lease ")))
      << ::testing::PrintToString(r);
  (*station)->WithController([](sim::TableController& c) {
    EXPECT_EQ(c.mode(), hardware::TableMode::kRate);  // the owner's motion, untouched
    EXPECT_EQ(c.owner_id(), 0xC0FFEEu);
  });
}

}  // namespace
}  // namespace gyrocal::clitest
