// The register map as a contract: tests/modbus/third_party_client.py, written from
// docs/modbus-register-map.md with pymodbus and no gyrocal code, drives the simulated
// station over loopback TCP.
#include <gtest/gtest.h>

#include <chrono>

#include "gyrocal/hardware/testing/turntables.h"
#include "gyrocal/sim/table_station.h"
#include "tests/run_process.h"

namespace gyrocal {
namespace {

TEST(ModbusThirdPartyTest, PymodbusClientDrivesTheStationFromTheDocument) {
  sim::TableStationOptions o;
  hardware::Capabilities& c = o.table.capabilities;
  c = hardware::testing::RateTable(500, 250);
  c.vendor = "gyrocal-sim";
  c.model = "rate table";  // the client prints it
  o.speed = 5;
  Result<std::unique_ptr<sim::TableStation>> st = sim::TableStation::Start(o);
  ASSERT_TRUE(st.ok()) << st.status();
  const testing::ProcessResult r = testing::RunProcess(
      "/usr/bin/python3", {GYROCAL_THIRD_PARTY_CLIENT, std::to_string((*st)->port())},
      std::chrono::seconds(30));
  EXPECT_TRUE(r.ExitedWith(0)) << r.err;
  EXPECT_NE(r.err.find("ok: rate table"), std::string::npos) << r.err;
  (*st)->WithController([](sim::TableController& t) {
    EXPECT_NE(t.mode(), hardware::TableMode::kRate);  // the client's stop arrived
  });
}

}  // namespace
}  // namespace gyrocal
