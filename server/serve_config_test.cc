// The server TOML (serve_config.h): defaults, dates, and errors naming file:line and key.
#include "gyrocal/server/serve_config.h"

#include <gtest/gtest.h>

#include <cmath>

namespace gyrocal::server {
namespace {

constexpr const char* kGood = R"(
[server]
address = "127.0.0.1:0"
data_dir = "/tmp/x"
[[token]]
token = "example-operator"
user = "alice"
role = "operator"
[retry]
max_attempts = 5
initial_backoff_s = 0.5
max_backoff_s = 10
[site]
latitude_deg = 52.3
[[station]]
id = "shock_table"
kind = "shock_table"
modbus = "127.0.0.1:15023"
grating_pitch_deg = 0.1
[station.certificate]
number = "C-1"
calibrated_on = 2026-01-15
due_on = "2027-01-15"
relative_uncertainty = 1e-3
[[station]]
id = "position_table"
kind = "position_table"
modbus = "127.0.0.1:15021"
)";

TEST(ServeConfigTest, ParsesWithDefaults) {
  auto c = ParseServeConfig(kGood, "s.toml");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->address, "127.0.0.1:0");
  ASSERT_EQ(c->tokens.size(), 1u);
  EXPECT_EQ(c->tokens[0].role, "operator");
  EXPECT_EQ(c->retry.max_attempts_per_step, 5);
  EXPECT_EQ(c->retry.initial_backoff.count(), 500000);
  ASSERT_EQ(c->stations.size(), 2u);
  const ServeStation& s = c->stations[0];
  EXPECT_EQ(s.modbus_port, 15023);
  EXPECT_EQ(s.topic, "gyrocal_samples_shock_table");
  EXPECT_EQ(s.job_types, std::vector<std::string>{"shock_delay"});
  EXPECT_DOUBLE_EQ(s.grating_pitch_deg, 0.1);
  ASSERT_TRUE(s.certificate.has_value());
  EXPECT_EQ(s.certificate->calibrated_on_us, 1768435200LL * 1'000'000);  // 2026-01-15Z
  EXPECT_EQ(s.certificate->due_on_us - s.certificate->calibrated_on_us, 365LL * 86'400'000'000);
  EXPECT_EQ(c->stations[1].job_types,
            (std::vector<std::string>{"multiposition", "allan_variance", "rate_scale_factor"}));
}

// [site] latitude_uncertainty_deg and heading_uncertainty_deg: NaN (the method's defaults)
// unless stated; a negative one is refused naming the key.
TEST(ServeConfigTest, SiteUncertaintiesAreOptional) {
  auto c = ParseServeConfig(kGood, "s.toml");
  ASSERT_TRUE(c.ok());
  EXPECT_TRUE(std::isnan(c->latitude_uncertainty_deg));
  EXPECT_TRUE(std::isnan(c->heading_uncertainty_deg));
  c = ParseServeConfig(
      "[site]\nlatitude_deg = 52\nlatitude_uncertainty_deg = 1e-4\nheading_uncertainty_deg = "
      "0.02\n",
      "s.toml");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->latitude_uncertainty_deg, 1e-4);
  EXPECT_EQ(c->heading_uncertainty_deg, 0.02);
  auto e = ParseServeConfig("[site]\nheading_uncertainty_deg = -1\n", "s.toml");
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.status().message().find("heading_uncertainty_deg"), std::string::npos) << e.status();
}

TEST(ServeConfigTest, ErrorsNameFileLineAndKey) {
  auto e = ParseServeConfig("[server]\nadress = \"x\"\n", "s.toml");
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.status().message().find("s.toml:2"), std::string::npos) << e.status();
  EXPECT_NE(e.status().message().find("server.adress"), std::string::npos) << e.status();
  e = ParseServeConfig("[[token]]\ntoken = \"long-enough\"\nuser = \"u\"\nrole = \"root\"\n",
                       "s.toml");
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.status().message().find("token[0].role"), std::string::npos) << e.status();
  e = ParseServeConfig("[[station]]\nid = \"a\"\nkind = \"rate_table\"\nmodbus = \"nope\"\n",
                       "s.toml");
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.status().message().find("station[0].modbus"), std::string::npos) << e.status();
  e = ParseServeConfig("[[station]]\nid = \"a\"\nkind = \"lathe\"\n", "s.toml");
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.status().message().find("station[0].kind"), std::string::npos) << e.status();
  e = ParseServeConfig("[server]\ntls_cert = \"c.pem\"\n", "s.toml");  // no tls_key
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.status().message().find("tls_cert and tls_key go together"), std::string::npos)
      << e.status();
  // A misspelt job type would leave the station silently taking no such jobs.
  e = ParseServeConfig(
      "[[station]]\nid = \"a\"\nkind = \"rate_table\"\nmodbus = \"h:1\"\n"
      "job_types = [\"rate_scale_factor\", \"alan_variance\"]\n",
      "s.toml");
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.status().message().find("s.toml:5"), std::string::npos) << e.status();
  EXPECT_NE(e.status().message().find("station[0].job_types has 'alan_variance'"),
            std::string::npos)
      << e.status();
  EXPECT_NE(e.status().message().find("allan_variance"), std::string::npos) << e.status();
  // A position table takes multi-position jobs by default: the latitude must be given.
  e = ParseServeConfig("[[station]]\nid = \"p\"\nkind = \"position_table\"\nmodbus = \"h:1\"\n",
                       "s.toml");
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.status().message().find("site.latitude_deg is required: station 'p'"),
            std::string::npos)
      << e.status();
  EXPECT_TRUE(ParseServeConfig("[site]\nlatitude_deg = 0\n[[station]]\nid = \"p\"\n"
                               "kind = \"position_table\"\nmodbus = \"h:1\"\n",
                               "s.toml")
                  .ok());  // the equator, stated
  // One token, two roles: which one applies would depend on the order.
  e = ParseServeConfig(
      "[[token]]\ntoken = \"same-token\"\nuser = \"a\"\nrole = \"operator\"\n"
      "[[token]]\ntoken = \"same-token\"\nuser = \"b\"\nrole = \"admin\"\n",
      "s.toml");
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.status().message().find("token[1].token is given twice"), std::string::npos)
      << e.status();
}

// [limits]: documented defaults (docs/server.md), each key settable, bad values named.
TEST(ServeConfigTest, LimitsHaveDefaultsAndAreChecked) {
  auto c = ParseServeConfig(kGood, "s.toml");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->limits.max_steps_per_job, 2000);
  EXPECT_EQ(c->limits.max_job_duration_s, 48 * 3600.0);
  EXPECT_EQ(c->limits.max_record_samples, 200'000'000);
  c = ParseServeConfig(
      "[limits]\nmax_steps_per_job = 50\nmax_job_duration_s = 3600\n"
      "max_record_samples = 1_000_000\n",
      "s.toml");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->limits.max_steps_per_job, 50);
  EXPECT_EQ(c->limits.max_job_duration_s, 3600.0);
  EXPECT_EQ(c->limits.max_record_samples, 1'000'000);
  auto e = ParseServeConfig("[limits]\nmax_steps_per_job = 0\n", "s.toml");
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.status().message().find("s.toml:2"), std::string::npos) << e.status();
  EXPECT_NE(e.status().message().find("limits.max_steps_per_job"), std::string::npos) << e.status();
  e = ParseServeConfig("[limits]\nmax_job_duration_s = -1\n", "s.toml");
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.status().message().find("limits.max_job_duration_s"), std::string::npos)
      << e.status();
  e = ParseServeConfig("[limits]\nmax_record_samples = 1.5\n", "s.toml");
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.status().message().find("limits.max_record_samples"), std::string::npos)
      << e.status();
  e = ParseServeConfig("[limits]\nmax_steps = 10\n", "s.toml");
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.status().message().find("limits.max_steps"), std::string::npos) << e.status();
}

}  // namespace
}  // namespace gyrocal::server
